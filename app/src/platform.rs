//! What differs between the desktop and the web, in one place: how work runs off the UI
//! thread ([`BackgroundJob`]), how a dropped file arrives ([`Drops`]), and how a training run is
//! driven ([`drive_run`]), and how an export reaches the user ([`deliver`]). The panels call these and hold no web-only code of their own; what
//! only the desktop has (paths, file dialogs, exports to a folder) they mark as native.
//!
//! Natively a job runs on a named thread and the UI polls its answer each frame. The web has no
//! threads: a job runs on the UI thread when it is first polled, or, if it was made
//! [`BackgroundJob::stepwise`], a slice at a time within each frame's budget. A panic inside a
//! job becomes an `Err` with its message, never a dead UI.

use web_time::Duration;

/// A unit of work in flight, its answer a `T`.
pub struct BackgroundJob<T> {
    name: &'static str,
    #[cfg(not(target_arch = "wasm32"))]
    answer: std::sync::mpsc::Receiver<Result<T, String>>,
    #[cfg(target_arch = "wasm32")]
    step: Option<Box<dyn FnMut(Duration) -> Option<T>>>,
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
            Self { name, step: Some(Box::new(step)) }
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

/// Drives a training run for one frame: natively it trains on its own thread and this does
/// nothing; on the web the trainer runs here, in slices, for `budget`
/// ([`training_budget`]).
#[cfg_attr(not(target_arch = "wasm32"), allow(unused_variables))]
pub fn drive_run(handle: &mut crisp::run::TrainerHandle, budget: Duration) {
    #[cfg(target_arch = "wasm32")]
    handle.tick(budget);
}

/// A frame's CPU time on the web that training and the UI share, ms: 40 of the 50 ms the page
/// may take, the rest left to the browser's painting (our measurement: egui's tessellation and
/// WebGL calls after `ui`).
pub const FRAME_BUDGET_MS: f32 = 40.0;

/// The most and the least a frame spends training, ms, all runs together: at most 20 so a
/// quick UI still paints at 30 fps or more, at least 2 so a run still moves under a slow UI.
pub const TRAINING_MS: (f32, f32) = (2.0, 20.0);

/// Each of `runs` running runs' share of this frame's training on the web: what
/// [`FRAME_BUDGET_MS`] leaves after the last frame's `ui` took `ui_ms`, within [`TRAINING_MS`],
/// split evenly.
pub fn training_budget(ui_ms: f32, runs: usize) -> Duration {
    let (least, most) = TRAINING_MS;
    let total = if ui_ms.is_finite() { (FRAME_BUDGET_MS - ui_ms).clamp(least, most) } else { least };
    Duration::from_secs_f32(total / 1e3 / runs.max(1) as f32)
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
    fn training_takes_what_the_ui_leaves_of_the_frame_split_between_runs() {
        let ms = |d: Duration| d.as_secs_f32() * 1e3;
        assert!((ms(training_budget(5.0, 1)) - 20.0).abs() < 1e-3, "a quick UI: the most");
        assert!((ms(training_budget(30.0, 1)) - 10.0).abs() < 1e-3, "40 - 30");
        assert!((ms(training_budget(30.0, 2)) - 5.0).abs() < 1e-3, "split between two runs");
        assert!((ms(training_budget(80.0, 1)) - 2.0).abs() < 1e-3, "a slow UI: the least");
        assert!((ms(training_budget(f32::NAN, 0)) - 2.0).abs() < 1e-3);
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
