// The page's worker: the workbench's own module (crisp_workbench.js, which scripts/web.sh builds)
// in a Web Worker, for jobs too long for the page's thread even in steps. The page
// (crisp_workbench::platform::BackgroundJob::offloaded) starts one per job, posts it one request
// and ends it once it has answered:
//   {job: "demos", task, count, seed}  ->  {progress: attempts} ..., then {bytes: Uint8Array}
// or {error: text} when it fails.
import init, { worker_generate_demos } from "./crisp_workbench.js";

const ready = init();

self.onmessage = async (event) => {
  const request = event.data;
  try {
    await ready;
    if (request.job === "demos") {
      const bytes = worker_generate_demos(request.task, request.count, request.seed, (attempts) => self.postMessage({ progress: attempts }));
      self.postMessage({ bytes }, [bytes.buffer]);
    } else {
      self.postMessage({ error: `no job called ${JSON.stringify(request.job)}` });
    }
  } catch (e) {
    self.postMessage({ error: String(e) });
  }
};
