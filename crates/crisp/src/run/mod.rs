//! A training run behind a handle: the one way the CLI, the workbench and the tests drive a
//! [`Trainer`].
//!
//! On native targets the run lives on its own named thread (`crisp-train-<name>`); commands go
//! in over a small bounded channel and [`Event`]s come out over a **bounded** channel, so a slow reader holds
//! the trainer back instead of piling up memory. On the web (no threads) the same handle trains
//! inside [`TrainerHandle::tick`] with a time budget per frame, an epoch in slices
//! ([`crate::trainer::EpochWork`]).
//!
//! A run that fails (an error, a NaN loss, a panic inside an epoch) reports
//! [`Event::Failed`] with the reason and ends; the caller lives on.

use std::collections::VecDeque;
use std::path::PathBuf;
#[cfg(not(target_arch = "wasm32"))]
use std::sync::mpsc;

use web_time::{Duration, Instant};

use crate::config::TrainConfig;
use crate::primitive::TrainedPrimitive;
use crate::trainer::{EpochReport, TrainError, Trainer};

mod driver;
use driver::Driver;
#[cfg(not(target_arch = "wasm32"))]
use driver::caught;

/// What a caller asks of a run.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// Stop stepping until [`Command::Resume`].
    Pause,
    /// Go on after a pause.
    Resume,
    /// End the run after the current epoch.
    Stop,
    /// Write a checkpoint into this run directory (`checkpoints/epoch-N`, `latest`).
    Checkpoint(PathBuf),
    /// Send a frozen copy of the current primitive ([`Event::Primitive`]): what the
    /// workbench's PIP stepper parses with while the run goes on. Works while paused. A RAPS
    /// run acts with the hand-made primitive and its low-level learner stays untrained, so the
    /// workbench takes `primitive::reference` for it instead of asking.
    SharePrimitive,
}

/// What a run reports.
#[derive(Clone, Debug)]
pub enum Event {
    /// A run made by [`TrainerHandle::build`] has its trainer: the demos it trains on.
    Started {
        /// The demos, as loaded.
        demos: Vec<crisp_expert::Episode>,
    },
    /// One epoch finished: metrics, and the curriculum snapshot and PIP traces when there were.
    Epoch(Box<EpochReport>),
    /// A checkpoint was written to this directory.
    Checkpointed(PathBuf),
    /// The primitive asked for with [`Command::SharePrimitive`].
    Primitive(std::sync::Arc<TrainedPrimitive>),
    /// The run paused.
    Paused,
    /// The run resumed.
    Resumed,
    /// Every configured epoch is done.
    Finished {
        /// Epochs run.
        epochs: usize,
    },
    /// The run was stopped.
    Stopped {
        /// Epochs run.
        epochs: usize,
    },
    /// The run failed and ended.
    Failed(String),
}

/// Where a run writes each epoch's record (`crisp train`: `metrics.csv` and `history.jsonl`).
/// It is called on the run's own thread, after the epoch and before the checkpoint that may
/// follow it, so a checkpoint never holds an epoch its log lacks.
pub trait EpochLog: Send {
    /// Appends one epoch.
    fn log(&mut self, report: &EpochReport) -> std::io::Result<()>;
    /// Makes everything appended so far durable (flushed and synced); called before each
    /// checkpoint is written and at the run's end.
    fn sync(&mut self) -> std::io::Result<()>;
}

/// How a run is driven.
pub struct RunOptions {
    /// Events the channel holds before the trainer waits for the reader (64).
    pub event_capacity: usize,
    /// Checkpoint into this run directory every `checkpoint_every` epochs and at the end.
    pub out_dir: Option<PathBuf>,
    /// Epochs between automatic checkpoints (0: only at the end; needs `out_dir`).
    pub checkpoint_every: usize,
    /// Keep only the newest this many checkpoints in `out_dir` (`None`: all).
    pub keep_last: Option<usize>,
    /// Where each epoch is logged, on the run's thread.
    pub log: Option<Box<dyn EpochLog>>,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self { event_capacity: 64, out_dir: None, checkpoint_every: 0, keep_last: None, log: None }
    }
}

impl std::fmt::Debug for RunOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunOptions")
            .field("event_capacity", &self.event_capacity)
            .field("out_dir", &self.out_dir)
            .field("checkpoint_every", &self.checkpoint_every)
            .field("keep_last", &self.keep_last)
            .field("log", &self.log.is_some())
            .finish()
    }
}

enum Mode {
    #[cfg(not(target_arch = "wasm32"))]
    Thread {
        commands: mpsc::SyncSender<Command>,
        events: mpsc::Receiver<Event>,
        thread: Option<std::thread::JoinHandle<()>>,
    },
    Inline {
        driver: Box<Driver>,
        commands: VecDeque<Command>,
        events: VecDeque<Event>,
    },
}

/// A training run that can be paused, resumed, stopped and checkpointed, reporting [`Event`]s.
pub struct TrainerHandle {
    name: String,
    config: TrainConfig,
    mode: Mode,
    ended: bool,
}

impl std::fmt::Debug for TrainerHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrainerHandle").field("name", &self.name).field("ended", &self.ended).finish_non_exhaustive()
    }
}

impl TrainerHandle {
    /// Starts `trainer` on its own thread (native) or inline (web: see [`TrainerHandle::tick`]).
    pub fn spawn(name: &str, trainer: Trainer, options: RunOptions) -> Result<Self, TrainError> {
        #[cfg(not(target_arch = "wasm32"))]
        {
            let config = trainer.config().clone();
            Self::spawn_with(name, config, options, false, move || Ok(trainer))
        }
        #[cfg(target_arch = "wasm32")]
        {
            Ok(Self::inline(name, trainer, options))
        }
    }

    /// Builds the trainer of `config` on the run's own thread and starts it there, so a caller
    /// such as the workbench's UI thread never waits on loading demos, building networks or the
    /// first PIP parse, and never dies of them: an invalid config, unreadable demos or a panic
    /// while building arrive as [`Event::Failed`]. A trainer that builds sends
    /// [`Event::Started`] first. On the web (no threads) it is built inline.
    pub fn build(name: &str, config: TrainConfig, options: RunOptions) -> Result<Self, TrainError> {
        #[cfg(not(target_arch = "wasm32"))]
        {
            let own = config.clone();
            Self::spawn_with(name, config, options, true, move || Trainer::new(own))
        }
        #[cfg(target_arch = "wasm32")]
        {
            let trainer = Trainer::new(config)?;
            let demos = trainer.demos().to_vec();
            let mut handle = Self::inline(name, trainer, options);
            let Mode::Inline { events, .. } = &mut handle.mode;
            events.push_back(Event::Started { demos });
            Ok(handle)
        }
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn spawn_with(
        name: &str,
        config: TrainConfig,
        options: RunOptions,
        announce: bool,
        make: impl FnOnce() -> Result<Trainer, TrainError> + Send + 'static,
    ) -> Result<Self, TrainError> {
        // Commands are few (a person clicking); 32 queued ones are far more than a run lags behind.
        let (command_tx, command_rx) = mpsc::sync_channel::<Command>(32);
        let (event_tx, event_rx) = mpsc::sync_channel::<Event>(options.event_capacity.max(1));
        let thread = std::thread::Builder::new()
            .name(format!("crisp-train-{name}"))
            .spawn(move || {
                let alive = std::cell::Cell::new(true);
                let mut send = |e: Event| {
                    // The reader hung up: nobody listens, end the run.
                    if event_tx.send(e).is_err() {
                        alive.set(false);
                    }
                };
                let trainer = match caught(make) {
                    Ok(Ok(trainer)) => trainer,
                    Ok(Err(e)) => return send(Event::Failed(e.to_string())),
                    Err(why) => return send(Event::Failed(format!("building the trainer {why}"))),
                };
                if announce {
                    send(Event::Started { demos: trainer.demos().to_vec() });
                }
                let mut driver = Driver { trainer, options, paused: false, done: false, work: None, last_slice: Duration::ZERO, deferred: Vec::new() };
                while !driver.done && alive.get() {
                    let next = if driver.paused { command_rx.recv().ok() } else { command_rx.try_recv().ok() };
                    if let Some(c) = next {
                        driver.command(c, &mut send);
                        continue;
                    }
                    if driver.paused {
                        // The sender is gone: nobody can resume us.
                        break;
                    }
                    driver.step(&mut send);
                }
            })
            .map_err(|e| TrainError::Config(format!("cannot start the training thread: {e}")))?;
        Ok(Self { name: name.to_owned(), config, mode: Mode::Thread { commands: command_tx, events: event_rx, thread: Some(thread) }, ended: false })
    }

    /// A run stepped by [`TrainerHandle::tick`] on the caller's thread (what the web build
    /// does; native callers may use it too).
    pub fn inline(name: &str, trainer: Trainer, options: RunOptions) -> Self {
        let config = trainer.config().clone();
        let driver = Box::new(Driver { trainer, options, paused: false, done: false, work: None, last_slice: Duration::ZERO, deferred: Vec::new() });
        Self { name: name.to_owned(), config, mode: Mode::Inline { driver, commands: VecDeque::new(), events: VecDeque::new() }, ended: false }
    }

    /// The run's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The run's resolved configuration.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    /// Sends a command (ignored once the run has ended).
    pub fn send(&mut self, command: Command) {
        match &mut self.mode {
            #[cfg(not(target_arch = "wasm32"))]
            Mode::Thread { commands, .. } => {
                // Fails only once the run has ended, or with 32 commands already queued.
                let _ignored_after_the_end = commands.try_send(command);
            }
            Mode::Inline { commands, .. } => commands.push_back(command),
        }
    }

    /// Pauses the run.
    pub fn pause(&mut self) {
        self.send(Command::Pause);
    }

    /// Resumes the run.
    pub fn resume(&mut self) {
        self.send(Command::Resume);
    }

    /// Stops the run after the current epoch.
    pub fn stop(&mut self) {
        self.send(Command::Stop);
    }

    /// Asks for a checkpoint into run directory `dir`.
    pub fn checkpoint(&mut self, dir: PathBuf) {
        self.send(Command::Checkpoint(dir));
    }

    /// For inline runs: apply queued commands, then train until `budget` is spent, an epoch in
    /// slices of a few milliseconds (a few env steps of a PIP attempt or of an episode, one
    /// update of one level), so a tick overruns its budget by at most one slice; at least one
    /// slice when not paused. Native threaded runs need no ticking.
    pub fn tick(&mut self, budget: Duration) {
        #[cfg_attr(target_arch = "wasm32", allow(irrefutable_let_patterns))]
        if let Mode::Inline { driver, commands, events } = &mut self.mode {
            let mut push = |e: Event| events.push_back(e);
            while let Some(c) = commands.pop_front() {
                driver.command(c, &mut push);
            }
            let start = Instant::now();
            while driver.wants_work() {
                driver.work(budget.saturating_sub(start.elapsed()), &mut push);
                // Every call runs at least one slice; another call starts only if a slice as
                // long as the last still ends within the budget (an epoch that ended early in
                // the budget used to start the next with one slice more, whatever was left).
                if start.elapsed() + driver.last_slice >= budget {
                    break;
                }
            }
        }
    }

    /// Every event that has arrived, oldest first, without waiting.
    pub fn drain(&mut self) -> Vec<Event> {
        let events: Vec<Event> = match &mut self.mode {
            #[cfg(not(target_arch = "wasm32"))]
            Mode::Thread { events, thread, .. } => {
                let mut arrived: Vec<Event> = events.try_iter().collect();
                // A thread that ended without saying how (a panic the driver did not catch)
                // still ends the run: its caller never waits on it for ever.
                let gone = thread.as_ref().is_some_and(std::thread::JoinHandle::is_finished);
                if gone && !self.ended && !Self::any_end(&arrived) {
                    let rest: Vec<Event> = events.try_iter().collect();
                    arrived.extend(rest);
                    if !Self::any_end(&arrived) {
                        arrived.push(Self::silent_end());
                    }
                }
                arrived
            }
            Mode::Inline { events, .. } => events.drain(..).collect(),
        };
        self.note_end(&events);
        events
    }

    /// Waits for the next event (native threaded runs; inline runs tick once). `None` once the
    /// run has ended and every event was read.
    pub fn next_event(&mut self, timeout: Duration) -> Option<Event> {
        let event = match &mut self.mode {
            #[cfg(not(target_arch = "wasm32"))]
            Mode::Thread { events, .. } => match events.recv_timeout(timeout) {
                Ok(e) => Some(e),
                // The thread is gone without having said how its run ended.
                Err(mpsc::RecvTimeoutError::Disconnected) if !self.ended => Some(Self::silent_end()),
                Err(_) => None,
            },
            Mode::Inline { events, .. } => {
                if events.is_empty() {
                    self.tick(timeout);
                }
                match &mut self.mode {
                    Mode::Inline { events, .. } => events.pop_front(),
                    #[cfg(not(target_arch = "wasm32"))]
                    Mode::Thread { .. } => None,
                }
            }
        };
        if let Some(e) = &event {
            self.note_end(std::slice::from_ref(e));
        }
        event
    }

    /// What the caller sees of a run thread that ended without reporting how.
    #[cfg(not(target_arch = "wasm32"))]
    fn silent_end() -> Event {
        Event::Failed("the run's thread ended without reporting why".into())
    }

    fn any_end(events: &[Event]) -> bool {
        events.iter().any(|e| matches!(e, Event::Finished { .. } | Event::Stopped { .. } | Event::Failed(_)))
    }

    fn note_end(&mut self, events: &[Event]) {
        if Self::any_end(events) {
            self.ended = true;
        }
    }

    /// Whether the run has reported its end (finished, stopped or failed).
    pub fn ended(&self) -> bool {
        self.ended
    }

    /// Waits for the thread to end (native); the remaining events are dropped.
    #[cfg_attr(target_arch = "wasm32", allow(unused_mut))]
    pub fn join(mut self) {
        #[cfg(not(target_arch = "wasm32"))]
        if let Mode::Thread { thread, events, .. } = &mut self.mode {
            // Keep draining so a trainer blocked on a full channel can finish.
            if let Some(t) = thread.take() {
                while !t.is_finished() {
                    let _dropped = events.recv_timeout(Duration::from_millis(20));
                }
                let _already_reported = t.join();
            }
        }
    }
}

impl Drop for TrainerHandle {
    fn drop(&mut self) {
        // Dropping the handle stops its run; the thread ends when it next sends or polls.
        self.send(Command::Stop);
    }
}
