// The web build's browser test: serves dist/web/ (scripts/web.sh builds it) on 127.0.0.1 and
// drives Debian's Chromium with playwright-core (no browser download) through the workbench on
// the maze and pick:
// - the canvas is drawn (not blank, the dark theme's panel colour present);
// - the 3-D view opens by URL (`view=3d`) and is drawn;
// - the PIP stepper opens by URL and steps a parse;
// - a bundled .npz dropped on the page (a DataTransfer drop event) changes the demos;
// - the canvas' Open file… button opens the browser's file chooser, and the chosen file loads;
// - Run expert generates demos in the page's worker (a Web Worker with the same module);
// - a smoke-preset training run's epoch counter moves while frames keep coming, and the longest
//   frame is reported (the app's own CPU time per frame, the page's longest gap between
//   animation frames, and the main thread's tasks over 50 ms);
// - a screenshot of each view goes to screenshots/web-<task>-<view>.png, and what was measured
//   to dist/browser-test.json.
// State is read through the page's crispStatus() hook (crisp_workbench::status), never from
// pixels. Timings are reported, not asserted (speed targets live in benchmarks).
//
//   node web/test/browser.mjs            (CHROMIUM=/path/to/chromium to use another build)

import { createServer } from "node:http";
import { readFile, mkdir, writeFile } from "node:fs/promises";
import { extname, join, normalize, resolve, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const root = resolve(dirname(fileURLToPath(import.meta.url)), "../..");
const site = join(root, "dist/web");
const shots = join(root, "screenshots");
const executablePath = process.env.CHROMIUM ?? "/usr/bin/chromium";

const types = { ".html": "text/html", ".js": "text/javascript", ".wasm": "application/wasm", ".png": "image/png" };

function serve() {
  const server = createServer(async (req, res) => {
    const path = normalize(decodeURIComponent(new URL(req.url, "http://x").pathname));
    const file = join(site, path === "/" ? "index.html" : path);
    if (!file.startsWith(site)) { res.writeHead(403).end(); return; }
    try {
      const body = await readFile(file);
      res.writeHead(200, { "content-type": types[extname(file)] ?? "application/octet-stream" }).end(body);
    } catch {
      res.writeHead(404).end();
    }
  });
  return new Promise((ok) => server.listen(0, "127.0.0.1", () => ok(server)));
}

const failures = [];
function check(ok, what) {
  console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
  if (!ok) failures.push(what);
  return ok;
}

async function status(page) {
  return page.evaluate(() => (window.crispStatus ? window.crispStatus() : { starting: true }));
}

/** Polls the status until `ok(status)` holds; returns it, or null after `seconds`. */
async function until(page, seconds, ok) {
  const end = Date.now() + seconds * 1000;
  let s = null;
  while (Date.now() < end) {
    s = await status(page);
    if (s.panic) throw new Error(`the workbench panicked: ${s.panic}`);
    if (!s.starting && ok(s)) return s;
    await page.waitForTimeout(100);
  }
  console.log("  last status:", JSON.stringify(s)?.slice(0, 600));
  return null;
}

/** Colours of a page screenshot, counted in the page itself (no image library here). */
async function colours(page, png) {
  return page.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement("canvas");
    c.width = img.width;
    c.height = img.height;
    const ctx = c.getContext("2d");
    ctx.drawImage(img, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    const seen = new Set();
    let panel = 0;
    for (let i = 0; i < d.length; i += 4) {
      seen.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
      // egui's dark theme: panels and windows are gray 27.
      if (Math.abs(d[i] - 27) <= 1 && Math.abs(d[i + 1] - 27) <= 1 && Math.abs(d[i + 2] - 27) <= 1) panel++;
    }
    return { distinct: seen.size, panel: panel / (d.length / 4) };
  }, png.toString("base64"));
}

async function shot(page, name) {
  const png = await page.screenshot({ path: join(shots, `web-${name}.png`) });
  return png;
}

async function open(page, query) {
  await page.goto(`${base}/?${query}`);
}

const server = await serve();
const base = `http://127.0.0.1:${server.address().port}`;
await mkdir(shots, { recursive: true });
const browser = await chromium.launch({
  executablePath,
  headless: true,
  // Debian's Chromium as root in a container; WebGL2 through SwiftShader (no GPU here); no
  // background connections (the network is closed).
  args: [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
  ],
});
const report = { chromium: browser.version(), tasks: {} };
try {
  // Each drops a bundled file with another number of demos (the kitchens have 28, the rest 100).
  for (const [task, dropFile] of [["maze", "kitchen.npz"], ["pick", "kitchen-easy.npz"]]) {
    const context = await browser.newContext({ viewport: { width: 1280, height: 800 }, colorScheme: "dark", acceptDownloads: true });
    // The page's own frame clock: the longest gap between animation frames.
    await context.addInitScript(() => {
      // max: since the page loaded; recent: since the test last set it to 0.
      const f = (window.__frames = { n: 0, last: 0, max: 0, recent: 0 });
      const tick = (t) => {
        if (f.last) {
          f.max = Math.max(f.max, t - f.last);
          f.recent = Math.max(f.recent, t - f.last);
        }
        f.last = t;
        f.n++;
        requestAnimationFrame(tick);
      };
      requestAnimationFrame(tick);
      // The main thread's long tasks (the browser's Long Tasks API: over 50 ms each, the
      // spans in which the page answers no input): since the test last emptied the list.
      window.__long_tasks = [];
      new PerformanceObserver((list) => {
        for (const e of list.getEntries()) window.__long_tasks.push(e.duration);
      }).observe({ type: "longtask" });
    });
    const page = await context.newPage();
    const logs = [];
    page.on("console", (m) => logs.push(`${m.type()}: ${m.text()}`));
    page.on("pageerror", (e) => logs.push(`pageerror: ${e}`));
    const r = (report.tasks[task] = {});
    try {
      // The scene, drawn.
      await open(page, `task=${task}&tab=scene&reset=1`);
      let s = await until(page, 60, (s) => s.demos > 0 && s.frames.count > 20 && !s.loading_demos);
      if (check(s !== null && s.task === task, `${task}: the workbench starts with its bundled demos`)) {
        const c = await colours(page, await shot(page, `${task}-scene`));
        check(c.distinct > 50 && c.panel > 0.2, `${task}: the canvas is drawn (${c.distinct} colours, ${(c.panel * 100).toFixed(0)} % panel grey)`);
      }

      // The 3-D view, opened by URL: the scene in perspective, drawn.
      await open(page, `task=${task}&tab=scene&view=3d&reset=1`);
      s = await until(page, 60, (s) => s.demos > 0 && !s.loading_demos && s.scene_view === "3d" && s.frames.count > 20);
      if (check(s !== null, `${task}: the 3-D view opens from the URL (view ${s?.scene_view})`)) {
        const c = await colours(page, await shot(page, `${task}-3d`));
        check(c.distinct > 50, `${task}: the 3-D view is drawn (${c.distinct} colours)`);
      }

      // The PIP stepper, opened by URL, parses demo 0 and takes 5 steps (each to the end of
      // the attempt on screen, or through the next one).
      await open(page, `task=${task}&tab=pip&demo=0&pip_steps=5&reset=1`);
      s = await until(page, 120, (s) => s.tab === "pip" && !s.pip.parsing && s.pip.frames > 0 && s.pip.pending_steps === 0);
      if (check(s !== null && s.pip.demo === 0 && s.pip.frame > 0 && s.pip.attempt >= 3, `${task}: the PIP stepper parses demo 0 and steps through its attempts (attempt ${s?.pip.attempt}, frame ${s?.pip.frame})`)) {
        r.pip = s.pip;
        console.log(`  ${s.pip.attempts} attempts, ${s.pip.segments} segments, ${s.pip.frames} frames (${s.pip.primitive})`);
        await shot(page, `${task}-pip`);
      }

      // A bundled .npz dropped on the page replaces the demos.
      const before = s ?? (await status(page));
      const bytes = await readFile(join(root, "assets/demos", dropFile));
      await page.evaluate(
        ({ name, b64 }) => {
          const data = Uint8Array.from(atob(b64), (ch) => ch.charCodeAt(0));
          const dt = new DataTransfer();
          dt.items.add(new File([data], name));
          const canvas = document.getElementById("workbench");
          for (const type of ["dragenter", "dragover", "drop"]) canvas.dispatchEvent(new DragEvent(type, { dataTransfer: dt, bubbles: true, cancelable: true }));
        },
        { name: dropFile, b64: bytes.toString("base64") },
      );
      s = await until(page, 60, (s) => s.demo_source.includes(dropFile) && !s.loading_demos);
      check(s !== null && s.demos > 0 && s.demos !== before.demos && s.task === dropFile.replace(".npz", ""), `${task}: dropping ${dropFile} loads its demos (${before.demos} -> ${s?.demos}, task ${s?.task})`);

      // The browser's file picker: the canvas' Open file… button (where the status hook says it
      // is) opens the browser's file chooser, which is given a bundled file.
      {
        await open(page, `task=${task}&tab=scene&reset=1`);
        let p = await until(page, 60, (s) => s.demos > 0 && !s.loading_demos && s.open_file_button !== null);
        const pickFile = task === "maze" ? "pick.npz" : "maze.npz";
        if (check(p !== null, `${task}: the Open file… button is drawn`)) {
          const box = await page.locator("#workbench").boundingBox();
          const [x, y, w, h] = p.open_file_button;
          // A real click gives the page user activation, so rfd opens the browser's file
          // chooser at once (Playwright's filechooser event) instead of its own Ok dialog.
          const chooser = page.waitForEvent("filechooser", { timeout: 15000 });
          await page.mouse.move(box.x + x + w / 2, box.y + y + h / 2);
          await page.waitForTimeout(100);
          await page.mouse.down();
          await page.waitForTimeout(50);
          await page.mouse.up();
          await (await chooser).setFiles(join(root, "assets/demos", pickFile));
          p = await until(page, 60, (s) => s.demo_source.includes(pickFile) && !s.loading_demos);
          check(p !== null && p.demos === 100 && p.task === pickFile.replace(".npz", ""), `${task}: the file picker opens ${pickFile} (${p?.demos} demos, task ${p?.task})`);
        }
      }

      // Run expert, from the URL: the task's expert makes 4 demos in the page's worker.
      await open(page, `task=${task}&tab=scene&generate=4&reset=1`);
      s = await until(page, 120, (s) => !s.generating && s.demo_source.startsWith("generated") && !s.loading_demos);
      check(s !== null && s.demos === 4 && s.generated_in === "worker", `${task}: Run expert generates 4 demos in the page's worker (${s?.demos} demos, ${s?.demo_source}, in the ${s?.generated_in})`);

      // The curriculum tab (the bundled example run).
      await open(page, `task=${task}&tab=curriculum&reset=1`);
      s = await until(page, 30, (s) => s.tab === "curriculum" && s.frames.count > 10);
      if (check(s !== null, `${task}: the curriculum tab opens`)) await shot(page, `${task}-curriculum`);

      // A smoke-preset crisp-irl run trains inside the page's frames.
      await open(page, `task=${task}&tab=training&train=crisp-irl&reset=1`);
      // (The bundled example run is a crisp-irl run too, loaded, not running.)
      const started = (run) => run.method === "crisp-irl" && run.status !== "loaded";
      s = await until(page, 30, (s) => s.runs.some(started));
      if (check(s !== null, `${task}: a crisp-irl run starts from the URL`)) {
        const run = () => status(page).then((s) => ({ s, run: s.runs.find(started) }));
        const first = await run();
        await page.evaluate(() => {
          window.__frames.recent = 0;
          window.__long_tasks = [];
        });
        // CRISP_WEB_TRACE=1 records a Chromium performance trace of the training to
        // dist/web-trace-<task>.json (read by scripts/web_trace_report.py).
        const tracing = process.env.CRISP_WEB_TRACE === "1";
        if (tracing) {
          await browser.startTracing(page, {
            path: join(root, `dist/web-trace-${task}.json`),
            categories: ["devtools.timeline", "disabled-by-default-devtools.timeline", "disabled-by-default-devtools.timeline.frame", "toplevel", "v8", "blink", "gpu", "cc", "viz", "benchmark", "renderer.scheduler"],
          });
        }
        const seen = [];
        // Epoch 0 parses the run's 10 demos with PIP, a slice per 4 env steps, before its episode.
        const end = Date.now() + 150_000;
        let last = first;
        while (Date.now() < end) {
          await page.waitForTimeout(500);
          last = await run();
          seen.push([last.run.epoch, last.s.frames.count]);
          if (last.run.epoch >= first.run.epoch + 4 || last.run.status !== "running") break;
        }
        if (tracing) await browser.stopTracing();
        // Frames kept coming while epochs went by: more than one frame per epoch.
        const epochs = last.run.epoch - first.run.epoch;
        const frames = last.s.frames.count - first.s.frames.count;
        check(epochs >= 2 && frames > epochs, `${task}: the epoch counter moves while frames keep coming (${epochs} epochs in ${frames} frames, status ${last.run.status})`);
        const page_max = await page.evaluate(() => window.__frames.max);
        const training_gap = await page.evaluate(() => window.__frames.recent);
        const long_tasks = await page.evaluate(() => window.__long_tasks);
        const warm_up_ms = await page.evaluate(() => window.crispHandle.warm_up_ms());
        const f = last.s.frames;
        r.training = { warm_up_ms, epochs, frames, app_longest_ms: f.longest_ms, app_mean_ms: f.mean_ms, app_longest_logic_ms: f.longest_logic_ms, app_longest_ui_ms: f.longest_ui_ms, longest_slice_ms: last.run.longest_slice_ms, longest_slice_phase: last.run.longest_slice_phase, longest_slice_by_epoch_ms: last.run.longest_slice_by_epoch_ms, page_longest_gap_ms: page_max, training_longest_gap_ms: training_gap, training_long_tasks: long_tasks.length, training_longest_task_ms: Math.max(0, ...long_tasks) };
        console.log(`  the learners' warm-up while the page loaded: ${warm_up_ms.toFixed(1)} ms`);
        console.log(`  the run's longest training slice: ${last.run.longest_slice_ms.toFixed(1)} ms, in its ${last.run.longest_slice_phase} phase; by epoch: ${last.run.longest_slice_by_epoch_ms.map((v) => v.toFixed(1)).join(", ")} ms`);
        console.log(`  frames: mean ${f.mean_ms.toFixed(1)} ms, longest ${f.longest_ms.toFixed(1)} ms of the app's CPU time (longest logic ${f.longest_logic_ms.toFixed(1)}, longest ui ${f.longest_ui_ms.toFixed(1)}); longest gap between animation frames ${training_gap.toFixed(1)} ms while it trained, ${page_max.toFixed(1)} ms since the page loaded`);
        console.log(`  the main thread's tasks over 50 ms while it trained: ${long_tasks.length}${long_tasks.length ? `, the longest ${Math.max(...long_tasks).toFixed(1)} ms` : ""}`);
        await shot(page, `${task}-training`);
      }

      // Settings persist in local storage: a page opened without a query comes back to the
      // tab and task it was left on.
      await open(page, `task=${task}&tab=pip`);
      await until(page, 30, (s) => s.tab === "pip" && s.frames.count > 5);
      await page.goto(`${base}/`);
      s = await until(page, 30, (s) => s.frames.count > 5);
      check(s !== null && s.task === task && s.tab === "pip", `${task}: task and tab persist across a reload (${s?.task}, ${s?.tab})`);

      // An export is a download.
      const download = page.waitForEvent("download", { timeout: 20_000 }).catch(() => null);
      await page.evaluate(() => window.crispHandle.export_config());
      const file = await download;
      check(file !== null && file.suggestedFilename().endsWith(".toml"), `${task}: Export > Training config downloads ${file?.suggestedFilename()}`);
      // Figures for papers are downloads too: the bundled run's curriculum histograms as PDF.
      const figure = page.waitForEvent("download", { timeout: 20_000 }).catch(() => null);
      await page.evaluate(() => window.crispHandle.export_figure("histograms", "pdf"));
      const pdf = await figure;
      const head = pdf ? (await readFile(await pdf.path())).subarray(0, 5).toString() : "";
      check(pdf !== null && pdf.suggestedFilename().endsWith(".pdf") && head === "%PDF-", `${task}: Export > Figure downloads ${pdf?.suggestedFilename()} (${head})`);
    } catch (e) {
      check(false, `${task}: ${e}`);
    }
    if (failures.length) console.log(logs.slice(-30).join("\n"));
    await context.close();
  }
} finally {
  await browser.close();
  server.close();
}
// What was measured, beside the site (dist/ is not committed; docs/results/workbench.md quotes it).
await writeFile(join(root, "dist/browser-test.json"), JSON.stringify(report, null, 2) + "\n");
console.log(JSON.stringify(report));
if (failures.length) {
  console.log(`${failures.length} check(s) failed`);
  process.exit(1);
}
console.log("browser test: all checks passed");
