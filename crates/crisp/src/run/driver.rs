//! The state machine of one run, shared by the thread and the inline driver: commands,
//! epochs (whole on the thread, in slices inline), the epoch log, checkpoints and failures
//! (panics caught).

use web_time::Duration;

use super::{Command, Event, RunOptions};
use crate::trainer::{EpochReport, EpochWork, TrainError, Trainer};

/// The state machine shared by the thread and the inline driver.
pub(super) struct Driver {
    pub(super) trainer: Trainer,
    pub(super) options: RunOptions,
    pub(super) paused: bool,
    pub(super) done: bool,
    /// The epoch the inline driver is working on in slices, if one is under way.
    pub(super) work: Option<EpochWork>,
    /// How long the last slice of training took ([`EpochWork::last_slice`]), what the inline
    /// driver's tick expects the next one to take.
    pub(super) last_slice: Duration,
    /// Stops and checkpoints that came while the inline driver was inside an epoch: applied,
    /// in order, once the ticks have finished it (a page never waits for the rest of an epoch).
    pub(super) deferred: Vec<Command>,
}

impl Driver {
    /// Applies a command; returns the events it caused.
    pub(super) fn command(&mut self, c: Command, out: &mut dyn FnMut(Event)) {
        // A stop or a checkpoint comes after the epoch under way, so that no checkpoint holds
        // half an epoch; the ticks go on with that epoch, paused or not ([`Self::wants_work`]).
        if matches!(c, Command::Stop | Command::Checkpoint(_)) && self.work.is_some() {
            self.deferred.push(c);
            return;
        }
        match c {
            Command::Pause if !self.paused => {
                self.paused = true;
                out(Event::Paused);
            }
            Command::Resume if self.paused => {
                self.paused = false;
                out(Event::Resumed);
            }
            Command::Stop => {
                self.done = true;
                if self.checkpoint_at_end(out) {
                    out(Event::Stopped { epochs: self.trainer.epoch() });
                }
            }
            Command::Checkpoint(dir) => {
                self.save(&dir, out);
            }
            Command::SharePrimitive => {
                let trainer = &self.trainer;
                match caught(|| trainer.primitive()) {
                    Ok(primitive) => out(Event::Primitive(std::sync::Arc::new(primitive))),
                    Err(why) => self.fail(format!("sharing the primitive: {why}"), out),
                }
            }
            Command::Pause | Command::Resume => {}
        }
    }

    /// Writes a checkpoint into run directory `dir` and reports it. A checkpoint that cannot
    /// be written (a full disk, a panic while saving) ends the run: training on would record
    /// nothing.
    /// Returns whether it was written.
    fn save(&mut self, dir: &std::path::Path, out: &mut dyn FnMut(Event)) -> bool {
        if let Err(e) = self.sync_log() {
            self.fail(format!("the run's log: {e}"), out);
            return false;
        }
        let trainer = &self.trainer;
        match caught(|| trainer.save_in_run(dir)) {
            Ok(Ok(path)) => {
                if let Some(keep) = self.options.keep_last
                    && let Err(e) = crate::checkpoint::prune(dir, keep)
                {
                    self.fail(format!("pruning old checkpoints: {e}"), out);
                    return false;
                }
                out(Event::Checkpointed(path));
                true
            }
            Ok(Err(e)) => {
                self.fail(format!("checkpoint: {e}"), out);
                false
            }
            Err(why) => {
                self.fail(format!("checkpoint: {why}"), out);
                false
            }
        }
    }

    /// Calls the run's log, if it has one; a panic in it is an error like any other.
    fn with_log(&mut self, f: impl FnOnce(&mut dyn super::EpochLog) -> std::io::Result<()>) -> Result<(), String> {
        match self.options.log.as_mut() {
            Some(log) => caught(|| f(log.as_mut())).and_then(|r| r.map_err(|e| e.to_string())),
            None => Ok(()),
        }
    }

    /// Syncs the run's log, if it has one.
    fn sync_log(&mut self) -> Result<(), String> {
        self.with_log(|log| log.sync())
    }

    /// Ends the run with `why`.
    fn fail(&mut self, why: String, out: &mut dyn FnMut(Event)) {
        self.done = true;
        out(Event::Failed(why));
    }

    /// The last checkpoint, where the run has a directory, and the log synced; whether
    /// nothing failed.
    fn checkpoint_at_end(&mut self, out: &mut dyn FnMut(Event)) -> bool {
        match self.options.out_dir.clone() {
            Some(dir) => self.save(&dir, out),
            None => match self.sync_log() {
                Err(e) => {
                    self.fail(format!("the run's log: {e}"), out);
                    false
                }
                Ok(()) => true,
            },
        }
    }

    /// Runs one epoch (catching panics) and reports it.
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    pub(super) fn step(&mut self, out: &mut dyn FnMut(Event)) {
        if self.nothing_left(out) {
            return;
        }
        let trainer = &mut self.trainer;
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| trainer.step_epoch().map(Some)));
        self.after_work(result, out);
    }

    /// Works on the current epoch in slices for about `budget` (at least one slice), reporting it
    /// once it is done: the inline driver's step, so that a frame of the web build never waits
    /// for a whole epoch.
    pub(super) fn work(&mut self, budget: Duration, out: &mut dyn FnMut(Event)) {
        if self.work.is_none() && self.nothing_left(out) {
            return;
        }
        let trainer = &mut self.trainer;
        let work = self.work.get_or_insert_with(|| EpochWork::new(true));
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| trainer.work_on(work, budget)));
        self.last_slice = work.last_slice();
        self.after_work(result, out);
    }

    /// Whether the inline driver's ticks have work: a run not done and not paused, or a paused
    /// one inside an epoch that a deferred stop or checkpoint waits on.
    pub(super) fn wants_work(&self) -> bool {
        !self.done && (!self.paused || (self.work.is_some() && !self.deferred.is_empty()))
    }

    /// Applies the stops and checkpoints deferred to the end of the epoch that just ended; a
    /// checkpoint still comes after a run that finished with that epoch, a stop does not.
    fn apply_deferred(&mut self, out: &mut dyn FnMut(Event)) {
        for c in std::mem::take(&mut self.deferred) {
            if !self.done || matches!(c, Command::Checkpoint(_)) {
                self.command(c, out);
            }
        }
    }

    /// Ends a run with nothing left to train (one resumed at its last epoch); whether it did.
    fn nothing_left(&mut self, out: &mut dyn FnMut(Event)) -> bool {
        if self.trainer.finished() {
            self.done = true;
            out(Event::Finished { epochs: self.trainer.epoch() });
            return true;
        }
        false
    }

    /// Reports what a piece of work gave: an epoch done, nothing yet, an error or a panic.
    fn after_work(&mut self, result: std::thread::Result<Result<Option<EpochReport>, TrainError>>, out: &mut dyn FnMut(Event)) {
        match result {
            Ok(Ok(Some(report))) => {
                self.work = None;
                if let Err(e) = self.with_log(|log| log.log(&report)) {
                    self.fail(format!("the run's log: {e}"), out);
                    return;
                }
                out(Event::Epoch(Box::new(report)));
                let epoch = self.trainer.epoch();
                if self.trainer.finished() {
                    self.done = true;
                    if self.checkpoint_at_end(out) {
                        out(Event::Finished { epochs: epoch });
                    }
                } else if self.options.checkpoint_every > 0
                    && epoch.is_multiple_of(self.options.checkpoint_every)
                    && let Some(dir) = self.options.out_dir.clone()
                {
                    self.save(&dir, out);
                }
                self.apply_deferred(out);
            }
            Ok(Ok(None)) => {}
            Ok(Err(e)) => {
                self.work = None;
                self.done = true;
                out(Event::Failed(e.to_string()));
            }
            Err(panic) => {
                self.work = None;
                self.done = true;
                out(Event::Failed(format!("the trainer panicked: {}", panic_message(panic.as_ref()))));
            }
        }
    }
}

/// Runs `f`, turning a panic into its message ("panicked: ...").
pub(super) fn caught<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|panic| format!("panicked: {}", panic_message(panic.as_ref())))
}

fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic.downcast_ref::<&str>().map(|s| (*s).to_owned()).or_else(|| panic.downcast_ref::<String>().cloned()).unwrap_or_else(|| "unknown panic".into())
}
