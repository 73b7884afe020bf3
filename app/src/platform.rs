//! What differs between the desktop and the web, in one place: how work runs off the UI
//! thread ([`BackgroundJob`]).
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
