//! The trainer handle: pause, resume, stop, checkpoint, events, and failures that end a run
//! without taking the caller down.

use std::time::Duration;

use crisp::config::{Method, TrainConfig};
use crisp::run::{Command, Event, RunOptions, TrainerHandle};
use crisp::trainer::Trainer;
use crisp_learn::sac::SacConfig;

fn tiny(method: Method, epochs: usize) -> TrainConfig {
    let net = SacConfig { hidden: vec![16], ..SacConfig::default() };
    TrainConfig::default().with(|w| {
        w.method = method;
        w.budget.epochs = epochs;
        w.budget.updates_per_epoch = 1;
        w.budget.batch_size = 16;
        w.budget.expert_batch = 8;
        w.budget.expert_rl_rows = 4;
        w.high = net.clone();
        w.low = net;
        w.regularizer.discriminator = crisp_learn::discriminator::DiscriminatorConfig { hidden: vec![16], ..Default::default() };
        w.budget.eval_every = 1000;
        w.budget.eval_episodes = 1;
        w.task.demo_count = Some(3);
    })
}

fn wait_for(h: &mut TrainerHandle, what: &str, pred: impl Fn(&Event) -> bool) -> Vec<Event> {
    let mut seen = Vec::new();
    for _ in 0..2000 {
        if let Some(e) = h.next_event(Duration::from_millis(50)) {
            let hit = pred(&e);
            seen.push(e);
            if hit {
                return seen;
            }
        }
    }
    panic!("no {what} event; saw {seen:?}");
}

#[test]
fn a_threaded_run_pauses_resumes_checkpoints_and_stops() {
    let dir = tempfile::tempdir().expect("tempdir");
    let trainer = Trainer::new(tiny(Method::Hier, 10_000)).expect("valid");
    let mut h = TrainerHandle::spawn("test", trainer, RunOptions { event_capacity: 4, ..RunOptions::default() }).expect("spawn");
    wait_for(&mut h, "epoch", |e| matches!(e, Event::Epoch(_)));
    h.pause();
    wait_for(&mut h, "paused", |e| matches!(e, Event::Paused));
    std::thread::sleep(Duration::from_millis(300));
    let during_pause = h.drain();
    assert!(during_pause.iter().all(|e| !matches!(e, Event::Epoch(_))), "epochs ran while paused: {during_pause:?}");
    h.checkpoint(dir.path().to_path_buf());
    let seen = wait_for(&mut h, "checkpointed", |e| matches!(e, Event::Checkpointed(_)));
    let Some(Event::Checkpointed(path)) = seen.last() else { unreachable!() };
    assert!(path.join("weights.safetensors").is_file(), "{}", path.display());
    // The PIP stepper asks a running (here: paused) training for its primitive.
    h.send(Command::SharePrimitive);
    let seen = wait_for(&mut h, "primitive", |e| matches!(e, Event::Primitive(_)));
    let Some(Event::Primitive(p)) = seen.last() else { unreachable!() };
    assert!(p.epoch >= 1, "the shared primitive is the trained one, epoch {}", p.epoch);
    let a = crisp::pip::Primitive::act(p.as_ref(), &[0.0; 126], &[0.1, 0.1, 0.42]);
    assert_eq!(a.len(), 4);
    h.resume();
    wait_for(&mut h, "resumed", |e| matches!(e, Event::Resumed));
    let before = match wait_for(&mut h, "epoch", |e| matches!(e, Event::Epoch(_))).pop() {
        Some(Event::Epoch(r)) => r.metrics.epoch,
        _ => unreachable!(),
    };
    h.stop();
    let end = wait_for(&mut h, "stopped", |e| matches!(e, Event::Stopped { .. }));
    let Some(Event::Stopped { epochs }) = end.last() else { unreachable!() };
    assert!(*epochs >= before);
    assert!(h.ended());
    h.join();
}

#[test]
fn a_run_finishes_and_writes_its_last_checkpoint() {
    let dir = tempfile::tempdir().expect("tempdir");
    let trainer = Trainer::new(tiny(Method::Flat, 3)).expect("valid");
    let options = RunOptions { out_dir: Some(dir.path().to_path_buf()), checkpoint_every: 2, ..RunOptions::default() };
    let mut h = TrainerHandle::spawn("finish", trainer, options).expect("spawn");
    let events = wait_for(&mut h, "finished", |e| matches!(e, Event::Finished { .. }));
    let epochs = events.iter().filter(|e| matches!(e, Event::Epoch(_))).count();
    let checkpoints = events.iter().filter(|e| matches!(e, Event::Checkpointed(_))).count();
    assert_eq!((epochs, checkpoints), (3, 2), "{events:?}");
    assert!(dir.path().join("checkpoints/epoch-000003/state.json").is_file());
    h.join();
}

#[test]
fn an_inline_run_steps_in_ticks() {
    let trainer = Trainer::new(tiny(Method::Flat, 3)).expect("valid");
    let mut h = TrainerHandle::inline("web-like", trainer, RunOptions::default());
    // A zero budget works one slice of the first epoch (a few env steps, an update): no epoch
    // yet, and the ticks add up to it.
    h.tick(Duration::ZERO);
    assert!(h.drain().is_empty(), "one slice is not an epoch");
    let mut ticks = 1;
    let first = loop {
        h.tick(Duration::ZERO);
        ticks += 1;
        let events = h.drain();
        if !events.is_empty() {
            break events;
        }
        assert!(ticks < 10_000, "the first epoch ends");
    };
    assert!(ticks > 3, "an epoch takes several slices ({ticks})");
    assert!(matches!(first.as_slice(), [Event::Epoch(e)] if e.metrics.epoch == 1), "{first:?}");
    h.pause();
    h.tick(Duration::from_secs(1));
    assert!(matches!(h.drain().as_slice(), [Event::Paused]));
    h.resume();
    h.tick(Duration::from_mins(1));
    let rest = h.drain();
    assert_eq!(rest.iter().filter(|e| matches!(e, Event::Epoch(_))).count(), 2, "{rest:?}");
    assert!(matches!(rest.last(), Some(Event::Finished { epochs: 3 })), "{rest:?}");
    assert!(h.ended());
}

#[test]
fn a_stop_in_the_middle_of_an_inline_epoch_ends_after_that_epoch_in_slices() {
    let trainer = Trainer::new(tiny(Method::CrispIrl, 5)).expect("valid");
    let mut h = TrainerHandle::inline("web-like", trainer, RunOptions::default());
    h.tick(Duration::ZERO);
    h.tick(Duration::ZERO);
    h.stop();
    // The ticks go on with the epoch a slice at a time (a page never waits for the rest of
    // it), and the stop comes once it ends.
    let (events, ticks) = ticks_until_ended(&mut h);
    assert!(ticks > 1, "the rest of the epoch took {ticks} tick(s)");
    assert!(matches!(events.as_slice(), [Event::Epoch(e), Event::Stopped { epochs: 1 }] if e.metrics.epoch == 1), "{events:?}");
}

#[test]
fn a_stop_while_paused_inside_an_inline_epoch_finishes_that_epoch_then_stops() {
    let trainer = Trainer::new(tiny(Method::CrispIrl, 5)).expect("valid");
    let mut h = TrainerHandle::inline("web-like", trainer, RunOptions::default());
    h.tick(Duration::ZERO);
    h.pause();
    h.tick(Duration::ZERO);
    assert!(matches!(h.drain().as_slice(), [Event::Paused]));
    h.tick(Duration::ZERO);
    assert!(h.drain().is_empty(), "a paused run does not train");
    h.stop();
    let (events, _) = ticks_until_ended(&mut h);
    assert!(matches!(events.as_slice(), [Event::Epoch(e), Event::Stopped { epochs: 1 }] if e.metrics.epoch == 1), "{events:?}");
}

/// Ticks `h` with no budget (one slice each) until its run ends: every event, and the ticks.
fn ticks_until_ended(h: &mut TrainerHandle) -> (Vec<Event>, usize) {
    let mut events = Vec::new();
    let mut ticks = 0;
    while !h.ended() {
        h.tick(Duration::ZERO);
        ticks += 1;
        events.extend(h.drain());
        assert!(ticks < 10_000, "the run ends");
    }
    (events, ticks)
}

#[test]
fn a_diverging_run_reports_why_and_ends() {
    // A learning rate this large blows the losses up: the run must end with Failed.
    let mut config = tiny(Method::Flat, 200);
    config.low.actor_lr = 1e30;
    config.low.critic_lr = 1e30;
    let trainer = Trainer::new(config).expect("valid");
    let mut h = TrainerHandle::spawn("diverges", trainer, RunOptions::default()).expect("spawn");
    let events = wait_for(&mut h, "failed", |e| matches!(e, Event::Failed(_)));
    let Some(Event::Failed(why)) = events.last() else { unreachable!() };
    assert!(why.contains("not finite") && why.contains("low level") && why.contains("epoch"), "{why}");
    assert!(h.ended());
    h.join();
}

#[test]
fn a_checkpoint_that_cannot_be_written_ends_the_run() {
    // The run directory's place is taken by a plain file: every checkpoint write fails.
    let dir = tempfile::tempdir().expect("tempdir");
    let blocked = dir.path().join("run");
    std::fs::write(&blocked, b"not a directory").expect("file");
    let trainer = Trainer::new(tiny(Method::Flat, 50)).expect("valid");
    let options = RunOptions { out_dir: Some(blocked.clone()), checkpoint_every: 1, ..RunOptions::default() };
    let mut h = TrainerHandle::spawn("blocked", trainer, options).expect("spawn");
    let events = wait_for(&mut h, "failed", |e| matches!(e, Event::Failed(_)));
    let epochs = events.iter().filter(|e| matches!(e, Event::Epoch(_))).count();
    assert_eq!(epochs, 1, "the run stops at the first failed checkpoint: {events:?}");
    let Some(Event::Failed(why)) = events.last() else { unreachable!() };
    assert!(why.starts_with("checkpoint: ") && why.contains("run"), "{why}");
    assert!(h.ended());
    h.join();
    assert_eq!(std::fs::read(&blocked).expect("still there"), b"not a directory", "nothing overwrote the file");
}

#[test]
fn diverged_weights_are_never_written() {
    let mut archive = crisp_learn::checkpoint::Archive::default();
    archive.weights.insert("low.actor.0.weight".into(), crisp_learn::checkpoint::Array::F32 { shape: vec![2], data: vec![0.5, f32::NAN] });
    let dir = tempfile::tempdir().expect("tempdir");
    let target = dir.path().join("epoch-000001");
    let e = archive.write_dir(&target).expect_err("refused");
    assert!(e.to_string().contains("low.actor.0.weight") && e.to_string().contains("diverged"), "{e}");
    assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 0, "no directory, not even a temporary one, is left");
}

#[test]
fn a_run_built_on_its_thread_announces_its_demos_or_reports_why_it_could_not_start() {
    let mut h = TrainerHandle::build("built", tiny(Method::Bc, 2), RunOptions::default()).expect("spawn");
    let events = wait_for(&mut h, "finished", |e| matches!(e, Event::Finished { .. }));
    let Some(Event::Started { demos }) = events.first() else { panic!("Started comes first: {events:?}") };
    assert_eq!(demos.len(), 3, "the config's demo_count");
    h.join();
    // Demos that cannot be read fail the run on its thread; the caller only sees the event.
    let dir = tempfile::tempdir().expect("tempdir");
    let junk = dir.path().join("junk.npz");
    std::fs::write(&junk, b"PK\x03\x04 not really").expect("write");
    let mut config = tiny(Method::Bc, 2);
    config.task.demos = Some(junk);
    let mut h = TrainerHandle::build("junk", config, RunOptions::default()).expect("spawn");
    let events = wait_for(&mut h, "failed", |e| matches!(e, Event::Failed(_)));
    let Some(Event::Failed(why)) = events.last() else { unreachable!() };
    assert!(why.contains("junk.npz"), "{why}");
    assert!(h.ended());
    h.join();
}

/// An epoch log that panics on its `which` call (0: the first `log`, 1: the first `sync`).
struct PanickingLog {
    which: usize,
}

impl crisp::run::EpochLog for PanickingLog {
    fn log(&mut self, _report: &crisp::trainer::EpochReport) -> std::io::Result<()> {
        assert!(self.which != 0, "the log's disk went away");
        Ok(())
    }
    fn sync(&mut self) -> std::io::Result<()> {
        assert!(self.which != 1, "the sync's disk went away");
        Ok(())
    }
}

#[test]
fn a_panic_outside_the_epoch_in_logging_or_checkpointing_ends_the_run_with_its_message() {
    for (which, message) in [(0, "the log's disk went away"), (1, "the sync's disk went away")] {
        let dir = tempfile::tempdir().expect("tempdir");
        let trainer = Trainer::new(tiny(Method::Flat, 50)).expect("valid");
        let log: Box<dyn crisp::run::EpochLog> = Box::new(PanickingLog { which });
        let options = RunOptions { out_dir: Some(dir.path().join("run")), checkpoint_every: 1, log: Some(log), ..RunOptions::default() };
        let mut h = TrainerHandle::spawn("panicking-log", trainer, options).expect("spawn");
        let events = wait_for(&mut h, "failed", |e| matches!(e, Event::Failed(_)));
        let Some(Event::Failed(why)) = events.last() else { unreachable!() };
        assert!(why.starts_with("the run's log: panicked: ") && why.contains(message), "{why}");
        assert!(h.ended(), "the caller sees the run end");
        assert!(!events.iter().any(|e| matches!(e, Event::Checkpointed(_))), "no checkpoint after a failed log: {events:?}");
        h.join();
    }
}
