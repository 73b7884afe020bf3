//! What differs between the desktop and the web, in one place: how work runs off the UI
//! thread ([`BackgroundJob`]), how a dropped file arrives ([`Drops`]), how much a training task
//! of the web trains ([`training_budget`]), and how an export reaches the user ([`deliver`]). The panels call these and hold no web-only code of their own; what
//! only the desktop has (paths, file dialogs, exports to a folder) they mark as native.
//!
//! Natively a job runs on a named thread and the UI polls its answer each frame. The web has no
//! threads: a job runs on the UI thread when it is first polled, or, if it was made
//! [`BackgroundJob::stepwise`], a slice at a time within each frame's budget, or, if it was made
//! [`BackgroundJob::offloaded`], in the page's worker (a Web Worker with the same module). A panic inside a
//! job becomes an `Err` with its message, never a dead UI.

use web_time::Duration;

/// A unit of work in flight, its answer a `T`.
pub struct BackgroundJob<T> {
    name: &'static str,
    #[cfg(not(target_arch = "wasm32"))]
    answer: std::sync::mpsc::Receiver<Result<T, String>>,
    #[cfg(target_arch = "wasm32")]
    step: Option<Box<dyn FnMut(Duration) -> Option<T>>>,
    /// The web's form of a job made [`BackgroundJob::offloaded`]: in the page's worker.
    #[cfg(target_arch = "wasm32")]
    worker: Option<InWorker<T>>,
}

impl<T> std::fmt::Debug for BackgroundJob<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BackgroundJob").field("name", &self.name).finish_non_exhaustive()
    }
}

/// A panic's message.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload.downcast_ref::<&str>().map(|s| (*s).to_owned()).or_else(|| payload.downcast_ref::<String>().cloned()).unwrap_or_else(|| "unknown panic".into())
}

impl<T: Send + 'static> BackgroundJob<T> {
    /// Runs `work` off the UI thread: on a thread named `name` natively, inside the first
    /// poll on the web.
    pub fn spawn(name: &'static str, work: impl FnOnce() -> T + Send + 'static) -> Self {
        #[cfg(not(target_arch = "wasm32"))]
        {
            let (tx, answer) = std::sync::mpsc::sync_channel(1);
            let thread_tx = tx.clone();
            let spawned = std::thread::Builder::new().name(name.into()).spawn(move || {
                let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(work)).map_err(|p| format!("{name} panicked: {}", panic_message(p.as_ref())));
                // The receiver is gone when the job was dropped (replaced, or the app closed).
                let _ = thread_tx.send(result);
            });
            if let Err(e) = spawned {
                let _ = tx.send(Err(format!("cannot start the {name} thread: {e}")));
            }
            Self { name, answer }
        }
        #[cfg(target_arch = "wasm32")]
        {
            let mut work = Some(work);
            Self::stepwise(name, move |_| work.take().map(|w| w()))
        }
    }

    /// Work made of small steps, for a job the web must spread over frames: `step(budget)`
    /// works for about `budget` and returns the answer once it has one. Natively the steps run
    /// back to back on a thread named `name`.
    pub fn stepwise(name: &'static str, step: impl FnMut(Duration) -> Option<T> + Send + 'static) -> Self {
        #[cfg(not(target_arch = "wasm32"))]
        {
            let mut step = step;
            Self::spawn(name, move || {
                loop {
                    if let Some(answer) = step(Duration::from_millis(100)) {
                        return answer;
                    }
                }
            })
        }
        #[cfg(target_arch = "wasm32")]
        {
            Self { name, step: Some(Box::new(step)), worker: None }
        }
    }

    /// One job in two forms, the platform choosing: `native` whole on a thread named `name`,
    /// or on the web `web` a step at a time (as [`BackgroundJob::stepwise`]). For work that
    /// natively uses every core (rayon) but must be sliced on the web.
    pub fn split(name: &'static str, native: impl FnOnce() -> T + Send + 'static, web: impl FnMut(Duration) -> Option<T> + Send + 'static) -> Self {
        #[cfg(not(target_arch = "wasm32"))]
        {
            drop(web);
            Self::spawn(name, native)
        }
        #[cfg(target_arch = "wasm32")]
        {
            drop(native);
            Self::stepwise(name, web)
        }
    }

    /// One job in three forms, for work too long for the page's thread even in steps (one
    /// expert episode of the rope takes most of a second): natively `native` whole on a thread
    /// named `name`; on the web in the page's worker (`web/worker.js`, the same module in a
    /// Web Worker), which gets `request` (a JSON object whose `job` names the work), may send
    /// progress counts (handed to `progress`) and answers with bytes that `decode` makes the
    /// answer; where no worker starts, `web` a step at a time (as [`BackgroundJob::stepwise`]).
    pub fn offloaded(
        name: &'static str,
        native: impl FnOnce() -> T + Send + 'static,
        web: impl FnMut(Duration) -> Option<T> + Send + 'static,
        request: &serde_json::Value,
        decode: impl FnOnce(Vec<u8>) -> Result<T, String> + 'static,
        progress: impl Fn(u64) + 'static,
    ) -> Self {
        #[cfg(not(target_arch = "wasm32"))]
        {
            drop((web, decode, progress));
            let _ = request;
            Self::spawn(name, native)
        }
        #[cfg(target_arch = "wasm32")]
        {
            drop(native);
            match InWorker::start(request, Box::new(decode), Box::new(progress)) {
                Ok(worker) => Self { name, step: None, worker: Some(worker) },
                Err(why) => {
                    log::warn!("{name}: no worker ({why}); the job runs in steps on the page's thread");
                    Self::stepwise(name, web)
                }
            }
        }
    }

    /// Where the job runs: `thread` (natively), `worker` (the page's worker) or `page` (on
    /// the page's thread, in steps).
    pub fn runs_in(&self) -> &'static str {
        #[cfg(not(target_arch = "wasm32"))]
        {
            "thread"
        }
        #[cfg(target_arch = "wasm32")]
        {
            if self.worker.is_some() { "worker" } else { "page" }
        }
    }

    /// `Some` once the job is done: its answer, or why there is none (a panic, a thread that
    /// could not start). On the web, first works for up to `budget`.
    pub fn poll(&mut self, budget: Duration) -> Option<Result<T, String>> {
        #[cfg(not(target_arch = "wasm32"))]
        {
            let _ = budget;
            match self.answer.try_recv() {
                Ok(answer) => Some(answer),
                Err(std::sync::mpsc::TryRecvError::Empty) => None,
                Err(std::sync::mpsc::TryRecvError::Disconnected) => Some(Err(format!("the {} thread stopped without an answer", self.name))),
            }
        }
        #[cfg(target_arch = "wasm32")]
        {
            if let Some(worker) = self.worker.as_mut() {
                let answer = worker.answer.borrow_mut().take()?;
                let decode = worker.decode.take();
                // Dropping it ends the worker.
                self.worker = None;
                return Some(answer.and_then(|bytes| decode.map_or_else(|| Err(format!("{} already answered", self.name)), |d| d(bytes))));
            }
            let Some(step) = self.step.as_mut() else { return Some(Err(format!("{} already answered", self.name))) };
            match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| step(budget))) {
                Ok(Some(answer)) => {
                    self.step = None;
                    Some(Ok(answer))
                }
                Ok(None) => None,
                Err(p) => {
                    self.step = None;
                    Some(Err(format!("{} panicked: {}", self.name, panic_message(p.as_ref()))))
                }
            }
        }
    }
}

/// A job in the page's worker: a Web Worker running `web/worker.js`, which loads the same
/// module and answers one request; ended (`terminate`) when the job is dropped.
#[cfg(target_arch = "wasm32")]
struct InWorker<T> {
    worker: web_sys::Worker,
    /// The worker's answer once it came: its bytes, or why there are none.
    answer: std::rc::Rc<std::cell::RefCell<Option<Result<Vec<u8>, String>>>>,
    decode: Option<Box<dyn FnOnce(Vec<u8>) -> Result<T, String>>>,
    _on_message: wasm_bindgen::closure::Closure<dyn FnMut(web_sys::MessageEvent)>,
    _on_error: wasm_bindgen::closure::Closure<dyn FnMut(web_sys::ErrorEvent)>,
}

#[cfg(target_arch = "wasm32")]
impl<T> InWorker<T> {
    /// The worker's script, beside the page (`scripts/web.sh` copies it into the site).
    const SCRIPT: &'static str = "./worker.js";

    fn start(request: &serde_json::Value, decode: Box<dyn FnOnce(Vec<u8>) -> Result<T, String>>, progress: Box<dyn Fn(u64)>) -> Result<Self, String> {
        use wasm_bindgen::JsCast;
        let js = |e: wasm_bindgen::JsValue| e.as_string().unwrap_or_else(|| format!("{e:?}"));
        let options = web_sys::WorkerOptions::new();
        options.set_type(web_sys::WorkerType::Module);
        let worker = web_sys::Worker::new_with_options(Self::SCRIPT, &options).map_err(js)?;
        let answer = std::rc::Rc::new(std::cell::RefCell::new(None));
        let slot = answer.clone();
        // `{progress: n}` any number of times, then `{bytes: Uint8Array}` or `{error: text}`.
        let on_message = wasm_bindgen::closure::Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |event: web_sys::MessageEvent| {
            let data = event.data();
            let field = |key: &str| js_sys::Reflect::get(&data, &wasm_bindgen::JsValue::from_str(key)).ok().filter(|v| !v.is_undefined());
            if let Some(n) = field("progress").and_then(|v| v.as_f64()) {
                progress(n as u64);
            } else if let Some(bytes) = field("bytes").and_then(|v| v.dyn_into::<js_sys::Uint8Array>().ok()) {
                *slot.borrow_mut() = Some(Ok(bytes.to_vec()));
            } else {
                let why = field("error").and_then(|v| v.as_string()).unwrap_or_else(|| "an answer without bytes".to_owned());
                *slot.borrow_mut() = Some(Err(format!("the worker: {why}")));
            }
        });
        let slot = answer.clone();
        let on_error = wasm_bindgen::closure::Closure::<dyn FnMut(web_sys::ErrorEvent)>::new(move |event: web_sys::ErrorEvent| {
            *slot.borrow_mut() = Some(Err(format!("the worker failed: {}", event.message())));
        });
        worker.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
        worker.set_onerror(Some(on_error.as_ref().unchecked_ref()));
        let message = js_sys::JSON::parse(&request.to_string()).map_err(js)?;
        worker.post_message(&message).map_err(js)?;
        Ok(Self { worker, answer, decode: Some(decode), _on_message: on_message, _on_error: on_error })
    }
}

#[cfg(target_arch = "wasm32")]
impl<T> Drop for InWorker<T> {
    fn drop(&mut self) {
        self.worker.terminate();
    }
}

/// A file dropped on the window, as the panels get it.
pub enum Dropped {
    /// Natively: its path, which the panels read off the UI thread.
    Path(std::path::PathBuf),
    /// On the web: its name and its bytes, read by the browser.
    Bytes(std::path::PathBuf, Result<Vec<u8>, String>),
}

/// Takes the files dropped on the window. Natively each comes at once as its path. The web reads
/// a dropped file asynchronously: the read runs as a browser task and lands in an inbox, which
/// a later frame's [`Drops::take`] hands over.
#[derive(Default)]
pub struct Drops {
    #[cfg(target_arch = "wasm32")]
    inbox: std::rc::Rc<std::cell::RefCell<Vec<(std::path::PathBuf, Result<Vec<u8>, String>)>>>,
}

impl Drops {
    /// The files dropped this frame (native) or whose reads have ended (web).
    #[cfg_attr(not(target_arch = "wasm32"), allow(clippy::unused_self))]
    pub fn take(&mut self, ctx: &egui::Context) -> Vec<Dropped> {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        #[cfg(not(target_arch = "wasm32"))]
        {
            dropped.iter().map(|f| Dropped::Path(f.path().to_path_buf())).collect()
        }
        #[cfg(target_arch = "wasm32")]
        {
            for file in dropped {
                let inbox = std::rc::Rc::clone(&self.inbox);
                let ctx = ctx.clone();
                wasm_bindgen_futures::spawn_local(async move {
                    let path = file.path().to_path_buf();
                    let bytes = file.bytes_async().await.map_err(|e| format!("{}: {e}", path.display()));
                    inbox.borrow_mut().push((path, bytes));
                    ctx.request_repaint();
                });
            }
            std::mem::take(&mut *self.inbox.borrow_mut()).into_iter().map(|(p, b)| Dropped::Bytes(p, b)).collect()
        }
    }

    /// Opens the browser's file picker (rfd's web dialog); the chosen file arrives like a
    /// dropped one, through a later [`Drops::take`]. Web only: natively the panels have a path
    /// field and a file dialog.
    #[cfg(target_arch = "wasm32")]
    pub fn pick(&self, ctx: &egui::Context) {
        let inbox = std::rc::Rc::clone(&self.inbox);
        let ctx = ctx.clone();
        wasm_bindgen_futures::spawn_local(async move {
            let dialog = rfd::AsyncFileDialog::new().set_title("Open demos, a policy or a run history").add_filter("workbench files", &["npz", "safetensors", "jsonl"]);
            if let Some(file) = dialog.pick_file().await {
                let bytes = file.read().await;
                inbox.borrow_mut().push((std::path::PathBuf::from(file.file_name()), Ok(bytes)));
            }
            ctx.request_repaint();
        });
    }
}

/// How much training one of the page's training tasks does, ms, all running runs together:
/// one gradient update of the CPU preset (8-22 ms in Chromium, our measurement in
/// `docs/results/workbench.md`) fits, and between tasks the browser has the main thread back
/// for frames and input. Training is not part of a frame: the page repaints at its own pace.
pub const TRAINING_TASK_MS: f32 = 16.0;

/// How often the page starts a training task, ms (browsers clamp repeated timers to about 4).
pub const TRAINING_TASK_EVERY_MS: i32 = 4;

/// Each of `runs` running runs' share of one training task ([`TRAINING_TASK_MS`], split evenly).
pub fn training_budget(runs: usize) -> Duration {
    Duration::from_secs_f32(TRAINING_TASK_MS / 1e3 / runs.max(1) as f32)
}

/// Whether `.rrd` exports exist: rerun's SDK writes them natively and does not build for the web.
pub const RRD: bool = cfg!(not(target_arch = "wasm32"));

/// Hands an export to the user: natively `bytes` are written to `dir/name` (the folder made if
/// missing; a temporary file, then renamed); on the web they become a download named `name`.
/// Returns what the status bar says.
#[cfg_attr(target_arch = "wasm32", allow(unused_variables))]
pub fn deliver(dir: &std::path::Path, name: &str, bytes: &[u8]) -> Result<String, String> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let path = dir.join(name);
        crisp_expert::write_atomically(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(format!("wrote {}", path.display()))
    }
    #[cfg(target_arch = "wasm32")]
    {
        crate::web::download(name, bytes).map(|()| format!("downloaded {name} ({} bytes)", bytes.len()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wait<T: Send + 'static>(mut job: BackgroundJob<T>) -> Result<T, String> {
        let start = web_time::Instant::now();
        loop {
            if let Some(answer) = job.poll(Duration::from_millis(5)) {
                return answer;
            }
            assert!(start.elapsed() < Duration::from_secs(30), "the job never answered");
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    #[test]
    fn a_training_task_is_split_evenly_between_the_running_runs() {
        let ms = |d: Duration| d.as_secs_f32() * 1e3;
        assert!((ms(training_budget(1)) - TRAINING_TASK_MS).abs() < 1e-3);
        assert!((ms(training_budget(2)) - TRAINING_TASK_MS / 2.0).abs() < 1e-3, "split between two runs");
        assert!((ms(training_budget(0)) - TRAINING_TASK_MS).abs() < 1e-3, "no runs: as one");
    }

    #[test]
    fn a_job_answers_and_a_panic_is_an_error() {
        assert_eq!(wait(BackgroundJob::spawn("crisp-test-job", || 6 * 7)), Ok(42));
        let e = wait(BackgroundJob::<u8>::spawn("crisp-test-panic", || panic!("bad file"))).expect_err("panicked");
        assert!(e.contains("crisp-test-panic") && e.contains("bad file"), "{e}");
    }

    #[test]
    fn a_stepwise_job_runs_its_steps_to_the_answer() {
        let mut n = 0;
        let job = BackgroundJob::stepwise("crisp-test-steps", move |_| {
            n += 1;
            (n == 5).then_some(n)
        });
        assert_eq!(wait(job), Ok(5));
    }
}
