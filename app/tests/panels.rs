//! Every panel driven by its labels (`egui_kittest`): the PIP stepper, training, the curriculum
//! and the exports. A few image snapshots (wgpu on lavapipe) guard the look.

use std::time::{Duration, Instant};

use crisp_workbench::training::RunStatus;
use crisp_workbench::{AppState, Tab, WorkbenchApp};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

fn harness_with(state: AppState) -> Harness<'static, WorkbenchApp> {
    let mut harness = Harness::builder().with_size(egui::vec2(1280.0, 800.0)).build_eframe(move |_cc| WorkbenchApp::with_state(state));
    harness.run_ok();
    harness
}

fn harness() -> Harness<'static, WorkbenchApp> {
    harness_with(AppState::default())
}

/// Steps frames until `done` holds (training happens on other threads), at most `limit`.
fn step_until(h: &mut Harness<'static, WorkbenchApp>, limit: Duration, what: &str, done: impl Fn(&WorkbenchApp) -> bool) {
    let t0 = Instant::now();
    while !done(h.state()) {
        assert!(t0.elapsed() < limit, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
}

/// Waits for the PIP stepper's parse (it runs on a thread) and returns side `k`'s.
fn parsed(h: &mut Harness<'static, WorkbenchApp>, k: usize) -> std::sync::Arc<crisp::pip::Parsed> {
    step_until(h, Duration::from_mins(2), "the PIP parse", |app| !app.pip().parsing());
    h.state().pip().sides[k].parsed.clone().unwrap_or_else(|| panic!("side {k} is parsed"))
}

#[test]
fn the_pip_stepper_parses_with_the_bundled_primitive_and_steps_through_attempts() {
    // Both mazes have a bundled trained primitive; the table-top tasks start with the hand-made one.
    for (task, name) in [(crisp_env::TaskKind::Maze, "bundled maze primitive"), (crisp_env::TaskKind::Pick, "scripted expert")] {
        let mut h = harness_with(AppState { task, ..AppState::default() });
        h.get_by_label(Tab::Pip.label()).click();
        h.run_ok();
        assert!(h.state().pip().primitive_label().contains(name), "{task}: {}", h.state().pip().primitive_label());
    }
    let mut h = harness_with(AppState { task: crisp_env::TaskKind::MazeEasy, ..AppState::default() });
    h.get_by_label(Tab::Pip.label()).click();
    h.run_ok();
    assert!(h.state().pip().primitive_label().contains("crisp-irl"), "bundled trained primitive: {}", h.state().pip().primitive_label());
    let parsed = parsed(&mut h, 0);
    assert!(parsed.trace.attempts.len() >= 3, "demo 0 needs a few attempts: {:?}", parsed.trace.attempts.len());
    // "Step" completes the rollout on screen, or the next one when it is complete. The
    // first attempt is on screen from the start; one that needs no step is complete there.
    let first_done = parsed.trace.attempts[0].path.len() == 1;
    for k in 1..=3 {
        h.get_by_label("Step").click();
        h.run_ok();
        let expected = if first_done { k } else { k - 1 };
        let shown = h.state().pip_current_attempt(0).expect("an attempt is shown");
        assert_eq!(shown, &parsed.trace.attempts[expected], "after {k} steps");
        h.get_by_label_contains(&format!("attempt {} of", expected + 1));
    }
    // A failed attempt in the list jumps there when clicked.
    if let Some(i) = parsed.trace.attempts.iter().position(|a| !a.reached) {
        let a = &parsed.trace.attempts[i];
        let label = format!("attempt {:>3}: {:>3} -> {:>3} missed, closest {:.3} m", i + 1, a.from, a.candidate, a.closest_distance);
        h.get_by_label(&label).click();
        h.run_ok();
        assert_eq!(h.state().pip_current_attempt(0), Some(a));
        h.get_by_label_contains("MISSED");
    }
}

#[test]
fn two_variants_side_by_side_and_the_straight_line_primitive() {
    let mut h = harness_with(AppState { task: crisp_env::TaskKind::MazeEasy, ..AppState::default() });
    h.get_by_label(Tab::Pip.label()).click();
    h.run_ok();
    h.get_by_label("Compare two variants").click();
    h.run_ok();
    let [paper, authors] = [0, 1].map(|k| parsed(&mut h, k));
    // Both sides hold a parse of the same demo, each with its segments.
    assert!(!paper.trace.segments.is_empty() && !authors.trace.segments.is_empty());
    h.state_mut().pip_choose(crisp_workbench::pip_view::PrimitiveChoice::HandMade);
    h.run_ok();
    assert!(h.state().pip().primitive_label().contains("straight line"));
    let straight = parsed(&mut h, 0);
    assert_ne!(straight.trace, paper.trace, "another primitive gives another parse");
}

#[test]
fn a_tiny_training_starts_shows_epochs_shares_its_primitive_and_stops() {
    let mut h = harness();
    h.get_by_label(Tab::Training.label()).click();
    h.run_ok();
    h.get_by_label("Smoke").click();
    h.run_ok();
    // The authors' protocol lays its choices over the smoke networks.
    h.get_by_label("Authors' protocol").click();
    h.run_ok();
    let config = h.state().train_config().clone();
    let smoke = crisp::config::TrainConfig::smoke().with(|w| {
        w.method = config.method;
        w.seed = config.seed;
        w.task.name = config.task.name;
    });
    assert_eq!(config, smoke.authors());
    let before = h.state().runs().len();
    h.get_by_label("Start run").click();
    h.run_ok();
    assert_eq!(h.state().runs().len(), before + 1, "{:?}", h.state().training_error());
    let name = h.state().runs()[before].name.clone();
    step_until(&mut h, Duration::from_mins(2), "two epochs", |app| app.runs()[before].history.metrics.len() >= 2);
    // The PIP stepper can parse with the running training's primitive.
    h.state_mut().pip_choose(crisp_workbench::pip_view::PrimitiveChoice::Run(name.clone()));
    step_until(&mut h, Duration::from_mins(1), "the run's primitive", |app| app.pip().primitive_label().starts_with(&format!("run {name}")));
    h.get_by_label("Stop").click();
    step_until(&mut h, Duration::from_mins(1), "the run to stop", |app| app.runs()[before].status != RunStatus::Running);
    let run = &h.state().runs()[before];
    assert!(matches!(run.status, RunStatus::Stopped | RunStatus::Finished), "{:?}", run.status);
    assert!(h.state().runs().iter().all(|r| r.status != RunStatus::Running));
}

#[test]
fn a_raps_run_shares_the_straight_line_it_acts_with_not_its_idle_learner() {
    let mut h = harness();
    let config = crisp::config::TrainConfig::smoke().with(|w| {
        w.method = crisp::config::Method::Raps;
        w.budget.epochs = 1000;
    });
    let name = h.state_mut().start_run(config).expect("starts");
    h.state_mut().pip_choose(crisp_workbench::pip_view::PrimitiveChoice::Run(name.clone()));
    let label = h.state().pip().primitive_label().to_owned();
    assert!(label.starts_with(&format!("run {name}")) && label.contains("RAPS acts with the hand-made straight line"), "{label}");
    h.state_mut().command_run(&name, crisp::run::Command::Stop);
    let i = h.state().runs().iter().position(|r| r.name == name).expect("listed");
    step_until(&mut h, Duration::from_mins(1), "the run to stop", |app| app.runs()[i].status != RunStatus::Running);
}

#[test]
fn a_failing_run_shows_why_and_the_app_lives_on() {
    let mut h = harness();
    let mut config = crisp::config::TrainConfig::default().with(|w| w.budget.epochs = 0);
    let e = h.state_mut().start_run(config.clone()).expect_err("zero epochs is rejected");
    assert!(e.contains("epochs"), "{e}");
    // Configs that once took the app down are refused with the field's name.
    let corpus = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/corpus/config");
    for e in std::fs::read_dir(corpus).expect("corpus") {
        let path = e.expect("entry").path();
        let text = std::fs::read_to_string(&path).expect("read");
        if let Ok(bad) = crisp::config::TrainConfig::from_toml(&text, &crisp::config::TrainConfig::default()) {
            let e = h.state_mut().start_run(bad).expect_err("refused");
            assert!(e.contains("invalid config") || e.contains('.'), "{}: {e}", path.display());
        }
    }
    // A run whose learning rate blows up ends as failed (NaN), with the reason on screen.
    config = crisp::config::TrainConfig::default().with(|w| {
        w.budget.epochs = 50;
        w.method = crisp::config::Method::Flat;
        w.budget.updates_per_epoch = 5;
        w.budget.batch_size = 16;
        w.budget.expert_rl_rows = 4;
        w.budget.eval_every = 1000;
    });
    config.low.actor_lr = 1e12;
    config.low.critic_lr = 1e12;
    let name = h.state_mut().start_run(config).expect("starts");
    let i = h.state().runs().iter().position(|r| r.name == name).expect("listed");
    step_until(&mut h, Duration::from_mins(2), "the run to end", |app| app.runs()[i].status != RunStatus::Running);
    match &h.state().runs()[i].status {
        RunStatus::Failed(why) => assert!(why.contains("not finite"), "{why}"),
        other => panic!("expected a failure, got {other:?}"),
    }
    h.get_by_label(Tab::Training.label()).click();
    h.run_ok();
    // In the runs table and in the status bar.
    assert_eq!(h.query_all_by_label_contains("failed: training diverged").count(), 2);
}

#[test]
fn the_curriculum_tab_scrubs_the_bundled_run_and_jumps_to_phases() {
    let mut h = harness();
    h.get_by_label(Tab::Curriculum.label()).click();
    h.run_ok();
    let run = &h.state().runs()[0];
    let n = run.history.snapshots.len();
    assert!(n >= 3, "the bundled run has snapshots: {n}");
    let last_epoch = run.history.snapshots[n - 1].epoch;
    h.get_by_label(&format!("final (epoch {last_epoch})")).click();
    h.run_ok();
    assert_eq!(h.curriculum_snapshot(), n - 1);
    let first_epoch = h.state().runs()[0].history.snapshots[0].epoch;
    h.get_by_label(&format!("initial (epoch {first_epoch})")).click();
    h.run_ok();
    assert_eq!(h.curriculum_snapshot(), 0);
}

trait CurriculumIndex {
    fn curriculum_snapshot(&mut self) -> usize;
}

impl CurriculumIndex for Harness<'static, WorkbenchApp> {
    fn curriculum_snapshot(&mut self) -> usize {
        self.state_mut().curriculum_mut().snapshot
    }
}

#[test]
fn exports_write_rrd_and_mcap_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let state = AppState { work_dir: dir.path().to_path_buf(), ..AppState::default() };
    let mut h = harness_with(state);
    parsed(&mut h, 0);
    h.state_mut().export_run(true);
    h.state_mut().export_run(false);
    h.state_mut().export_pip(false);
    h.state_mut().export_pip(true);
    h.run_ok();
    let mut names: Vec<String> = std::fs::read_dir(dir.path()).expect("dir").map(|e| e.expect("entry").file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names.iter().filter(|n| std::path::Path::new(n).extension().is_some_and(|e| e == "mcap")).count(), 2, "{names:?}");
    assert_eq!(names.iter().filter(|n| std::path::Path::new(n).extension().is_some_and(|e| e == "rrd")).count(), 2, "{names:?}");
    assert!(names.iter().all(|n| !n.contains(".tmp")), "{names:?}");
    for n in &names {
        assert!(std::fs::metadata(dir.path().join(n)).expect("meta").len() > 100, "{n} is not empty");
    }
    assert!(h.state().last_notice().is_some_and(|t| t.starts_with("wrote ")));
}

#[test]
fn demos_the_expert_made_are_saved_as_an_npz_file_that_reads_back_the_same() {
    let dir = tempfile::tempdir().expect("tempdir");
    let state = AppState { task: crisp_env::TaskKind::PickEasy, work_dir: dir.path().to_path_buf(), ..AppState::default() };
    let mut h = harness_with(state);
    step_until(&mut h, Duration::from_mins(1), "the bundled demos", |app| !app.loading_demos());
    assert!(h.query_by_label("Save demos as .npz").is_none(), "bundled demos have their file");
    h.get_by_label("Run expert").click();
    h.run_ok();
    step_until(&mut h, Duration::from_mins(3), "the expert's demos", |app| !app.generating());
    h.run_ok();
    h.get_by_label("Save demos as .npz").click();
    h.run_ok();
    let path = dir.path().join("demos-pick-easy-seed0.npz");
    let saved = crisp_expert::DemoSet::load(&path, Some(crisp_env::TaskKind::PickEasy.make().spec())).expect("a valid demo file");
    assert_eq!(Some(&saved), h.state().demos());
    assert!(h.state().last_notice().is_some_and(|t| t.starts_with("wrote ")));
}

#[test]
fn a_saved_policy_file_of_another_task_is_dropped_at_start_with_a_message() {
    // The bundled primitive is maze-easy's (124-D); the faithful maze's observation is 126-D.
    let path = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/primitives/maze-easy-crisp-irl.safetensors"));
    let mut state = AppState::default();
    state.pip.primitive = crisp_workbench::pip_view::PrimitiveChoice::File(path);
    let mut h = harness_with(state);
    step_until(&mut h, Duration::from_mins(1), "the saved policy's read", |app| !app.pip().opening());
    assert_eq!(h.state().state().pip.primitive, crisp_workbench::pip_view::PrimitiveChoice::HandMade, "the saved choice is dropped");
    h.get_by_label(Tab::Pip.label()).click();
    h.run_ok();
    h.get_by_label_contains("a primitive of task maze-easy cannot parse maze demos");
    let parsed = parsed(&mut h, 0);
    assert!(!parsed.trace.segments.is_empty(), "the hand-made primitive parses instead");
}

#[test]
fn a_demo_file_opened_from_disk_loads_off_the_ui_thread_and_switches_the_task() {
    let mut h = harness();
    let path = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demos/pick.npz"));
    h.state_mut().load_path(path.clone());
    assert!(h.state().loading_demos(), "the load runs on its own thread");
    assert_eq!(h.state().state().task, crisp_env::TaskKind::Maze, "the maze's demos stay until it is done");
    step_until(&mut h, Duration::from_mins(1), "the load", |app| !app.loading_demos());
    assert_eq!(h.state().state().task, crisp_env::TaskKind::Pick);
    assert_eq!(h.state().state().demo_path.as_ref(), Some(&path), "saved for the next start");
    assert_eq!(h.state().demos().map(|d| d.task.as_str()), Some("pick"));
}

/// The crafted files of `tests/corpus/`, saved as the workbench's open demo file or policy
/// choice, never take it down: it starts on the bundled demos and the hand-made primitive, shows
/// why, and drops the saved choice.
#[test]
fn saved_crafted_files_are_dropped_at_start_with_a_message() {
    let corpus = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/corpus");
    for e in std::fs::read_dir(corpus.join("npz")).expect("corpus") {
        let path = e.expect("entry").path();
        let state = AppState { demo_path: Some(path.clone()), ..AppState::default() };
        let mut h = harness_with(state);
        step_until(&mut h, Duration::from_mins(1), "the saved file's load", |app| !app.loading_demos());
        assert!(h.state().load_error().is_some_and(|e| e.contains(&*path.file_name().expect("name").to_string_lossy())), "{}: {:?}", path.display(), h.state().load_error());
        assert_eq!(h.state().state().demo_path, None, "{}: the saved file is dropped", path.display());
        assert_eq!(h.state().demos().map(|d| d.episodes.len()), Some(100), "{}: the bundled demos instead", path.display());
    }
    for e in std::fs::read_dir(corpus.join("policy")).expect("corpus") {
        let path = e.expect("entry").path();
        let mut state = AppState::default();
        state.pip.primitive = crisp_workbench::pip_view::PrimitiveChoice::File(path.clone());
        let mut h = harness_with(state);
        step_until(&mut h, Duration::from_mins(1), "the saved policy's read", |app| !app.pip().opening());
        assert_eq!(h.state().state().pip.primitive, crisp_workbench::pip_view::PrimitiveChoice::HandMade, "{}", path.display());
        let error = h.state().pip().error().unwrap_or_default().to_owned();
        assert!(error.contains(&*path.file_name().expect("name").to_string_lossy()), "{}: {error}", path.display());
    }
}

#[test]
fn a_bad_policy_or_history_file_shows_an_error_and_keeps_the_old_one() {
    let mut h = harness();
    let before = h.state().pip().primitive_label().to_owned();
    let dir = tempfile::tempdir().expect("tempdir");
    let bad = dir.path().join("broken.safetensors");
    std::fs::write(&bad, b"\x10\x00\x00\x00\x00\x00\x00\x00{not json").expect("write");
    h.state_mut().open_file(bad);
    assert!(h.state().pip().opening(), "the policy is read on its own thread");
    step_until(&mut h, Duration::from_mins(1), "the policy's read", |app| !app.pip().opening());
    h.get_by_label(Tab::Pip.label()).click();
    h.run_ok();
    h.get_by_label_contains("broken.safetensors");
    assert_eq!(h.state().pip().primitive_label(), before, "the old primitive stays");
    assert_eq!(h.state().state().pip.primitive, crisp_workbench::pip_view::PrimitiveChoice::Bundled, "the old choice stays");

    // Every crafted history of the corpus is refused with its name; the runs stay as they were.
    let runs = h.state().runs().len();
    let corpus = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/corpus/history");
    for e in std::fs::read_dir(corpus).expect("corpus") {
        let path = e.expect("entry").path();
        h.state_mut().open_file(path.clone());
        assert!(h.state().opening_history(), "{}: read on its own thread", path.display());
        step_until(&mut h, Duration::from_mins(1), "the history's read", |app| !app.opening_history());
        let notice = h.state().last_notice().unwrap_or_default().to_owned();
        assert!(notice.contains(&*path.file_name().expect("name").to_string_lossy()), "{}: {notice}", path.display());
        assert_eq!(h.state().runs().len(), runs, "{}: no run added", path.display());
    }
}

#[test]
fn a_policy_and_a_history_opened_from_disk_load_off_the_ui_thread() {
    let mut h = harness();
    let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets");
    let policy = assets.join("primitives/maze-crisp-irl.safetensors");
    h.state_mut().open_file(policy.clone());
    assert!(h.state().pip().opening(), "the policy is read on its own thread");
    step_until(&mut h, Duration::from_mins(1), "the policy's read", |app| !app.pip().opening());
    assert_eq!(h.state().pip().error(), None);
    assert!(h.state().pip().primitive_label().contains(&*policy.display().to_string()), "{}", h.state().pip().primitive_label());
    assert_eq!(h.state().state().pip.primitive, crisp_workbench::pip_view::PrimitiveChoice::File(policy), "saved as the choice");
    let parsed = parsed(&mut h, 0);
    assert!(!parsed.trace.segments.is_empty(), "the opened primitive parses");

    let runs = h.state().runs().len();
    h.state_mut().open_file(assets.join("runs/maze-crisp-irl-seed0.jsonl"));
    step_until(&mut h, Duration::from_mins(1), "the history's read", |app| !app.opening_history());
    assert_eq!(h.state().runs().len(), runs + 1, "{:?}", h.state().last_notice());
    assert!(!h.state().runs()[runs].history.metrics.is_empty());

    // A run folder's config.toml gives the loaded run its task; a broken one is refused by name.
    let dir = tempfile::tempdir().expect("tempdir");
    let history = dir.path().join("history.jsonl");
    std::fs::copy(assets.join("runs/maze-crisp-irl-seed0.jsonl"), &history).expect("copy");
    std::fs::write(dir.path().join("config.toml"), "version = 2\nmethod = \"hier\"\n[task]\nname = \"pick\"\n").expect("write");
    h.state_mut().open_file(history.clone());
    step_until(&mut h, Duration::from_mins(1), "the history's read", |app| !app.opening_history());
    assert_eq!(h.state().runs().len(), runs + 2, "{:?}", h.state().last_notice());
    let loaded = &h.state().runs()[runs + 1].config;
    assert_eq!((loaded.task.name, loaded.method), (crisp_env::TaskKind::Pick, crisp::config::Method::Hier));
    std::fs::write(dir.path().join("config.toml"), "version = 2\n[task]\nname = \"mase\"\n").expect("write");
    h.state_mut().open_file(history);
    step_until(&mut h, Duration::from_mins(1), "the history's read", |app| !app.opening_history());
    assert_eq!(h.state().runs().len(), runs + 2, "no run from a broken config");
    assert!(h.state().last_notice().is_some_and(|n| n.contains("config.toml")), "{:?}", h.state().last_notice());
}

#[test]
fn snapshots_of_the_scene_and_pip_tabs() {
    let mut h = harness();
    h.state_mut().set_show_frame_time(false);
    // The demo list shows the replay check's progress: snapshot once it is done.
    step_until(&mut h, Duration::from_mins(2), "the demos' replay check", |app| !app.demos_checking());
    h.run_ok();
    h.snapshot("scene");
    h.get_by_label(Tab::Pip.label()).click();
    h.run_ok();
    parsed(&mut h, 0);
    h.run_ok();
    for _ in 0..3 {
        h.get_by_label("Step").click();
        h.run_ok();
    }
    h.snapshot("pip_after_three_steps");
}

#[test]
fn the_kitchen_in_3d_names_each_part_in_its_legend() {
    let mut h = harness_with(AppState { task: crisp_env::TaskKind::Kitchen, ..AppState::default() });
    h.state_mut().set_show_frame_time(false);
    step_until(&mut h, Duration::from_mins(2), "the demos' replay check", |app| !app.demos_checking());
    h.get_by_label("3-D").click();
    h.run_ok();
    h.run_ok();
    for part in ["microwave", "slide cabinet", "light switch", "hinge cabinet/left", "hinge cabinet/right", "knob/0", "object", "gripper", "goal", "trajectory"] {
        h.get_by_label(part);
    }
    h.snapshot("kitchen_3d");
    // Back to a flat view.
    h.get_by_label("Front").click();
    h.run_ok();
    h.get_by_label("3-D");
}

#[test]
fn the_task_picker_opens_pick_with_its_demos_views_and_hand_made_primitive() {
    let mut h = harness();
    h.get_by_label("Task").click();
    h.run_ok();
    h.get_by_label("pick").click();
    h.run_ok();
    let demos = h.state().demos().expect("the pick demos are loaded");
    assert_eq!(demos.task, "pick");
    assert_eq!(demos.obs_dim, 20);
    h.get_by_label_contains("bundled assets/demos/pick.npz");
    // The 3-D scene offers its views, and the PIP stepper parses with the scripted expert
    // (the bundled trained primitive is the maze's).
    h.get_by_label("Front");
    h.get_by_label(Tab::Pip.label()).click();
    h.run_ok();
    assert!(h.state().pip().primitive_label().contains("scripted expert"), "{}", h.state().pip().primitive_label());
    let parsed = parsed(&mut h, 0);
    assert!(!parsed.trace.segments.is_empty());
    h.get_by_label("Step").click();
    h.run_ok();
    assert!(h.state().pip_current_attempt(0).is_some());
}

#[test]
fn a_demo_file_of_another_task_switches_the_workbench_to_it() {
    let mut h = harness();
    let (name, bytes) = crisp::bundled_demos(crisp_env::TaskKind::Hollow);
    h.state_mut().load_bytes(name, bytes, crisp_workbench::demos::DemoSource::File(name.into()));
    h.run_ok();
    assert_eq!(h.state().task(), crisp_env::TaskKind::Hollow);
    assert_eq!(h.state().demos().map(|d| d.task.as_str()), Some("hollow"));
    assert!(h.state().load_error().is_none(), "{:?}", h.state().load_error());
}

#[test]
fn the_rope_checks_its_demos_across_frames_and_parses_with_the_poke_expert() {
    let mut h = harness();
    h.state_mut().open_task(crisp_env::TaskKind::Rope);
    h.step();
    assert_eq!(h.state().demos().map(|d| d.task.as_str()), Some("rope"));
    // The replay check goes on frame by frame; the window keeps drawing meanwhile.
    step_until(&mut h, Duration::from_mins(5), "the rope demos' replay check", |app| !app.demos_checking());
    h.get_by_label_contains("100 replay to the goal");
    h.state_mut().open_tab(Tab::Pip);
    h.run_ok();
    assert!(h.state().pip().primitive_label().contains("poke expert"), "{}", h.state().pip().primitive_label());
    let parsed = parsed(&mut h, 0);
    assert!(!parsed.trace.segments.is_empty());
}

#[test]
fn the_kitchen_opens_in_3d_checks_its_28_demos_and_parses_with_its_expert() {
    let mut h = harness();
    h.state_mut().open_task(crisp_env::TaskKind::Kitchen);
    h.step();
    assert_eq!(h.state().demos().map(|d| d.task.as_str()), Some("kitchen"));
    step_until(&mut h, Duration::from_mins(5), "the kitchen demos' replay check", |app| !app.demos_checking());
    h.get_by_label_contains("28 replay to the goal");
    // A 3-D scene: the projection selector is there.
    h.get_by_label("Front");
    h.state_mut().open_tab(Tab::Pip);
    h.run_ok();
    assert!(h.state().pip().primitive_label().contains("scripted expert"), "{}", h.state().pip().primitive_label());
    // Side 0 parses with Algorithm 1, side 1 with the authors' rule (the kitchen's default in
    // training). On the element subgoals Algorithm 1 labels only the goal; the authors' rule
    // makes the microwave and the knob separate segments.
    let paper = parsed(&mut h, 0);
    assert_eq!(paper.trace.segments.len(), 1, "{:?}", paper.trace.segments);
    let authors = parsed(&mut h, 1);
    let segments = &authors.trace.segments;
    assert!(segments.len() >= 3, "the microwave and the knob are separate segments: {segments:?}");
    assert!(segments.windows(2).all(|w| w[0].end == w[1].start), "{segments:?}");
}

#[test]
fn a_launch_opens_what_it_names_and_the_status_reports_it() {
    // What `?task=pick&tab=pip&demo=1&pip_steps=3&train=bc` opens on the web, natively.
    let (launch, errors) = crisp_workbench::Launch::from_query("?task=pick&tab=pip&demo=1&pip_steps=3&train=bc");
    assert!(errors.is_empty(), "{errors:?}");
    let mut h = harness();
    launch.apply(h.state_mut()).expect("opens");
    h.run_ok();
    step_until(&mut h, Duration::from_mins(2), "the parse and its 3 steps", |app| {
        let s = app.status();
        !s.pip.parsing && s.pip.frames > 0 && s.pip.frame == 3
    });
    let s = h.state().status();
    assert_eq!((s.task.as_str(), s.tab.as_str(), s.selected_demo), ("pick", "pip", Some(1)));
    assert_eq!(s.pip.demo, Some(1));
    assert!(s.pip.attempts > 0 && s.pip.segments > 0, "{:?}", s.pip);
    assert!(s.demos > 0 && s.demo_source.contains("pick.npz"), "{}", s.demo_source);
    let run = s.runs.iter().find(|r| r.method == "bc").expect("the bc run");
    assert_eq!((run.epochs, run.status.as_str()), (crisp_workbench::launch::LAUNCH_EPOCHS, "running"));
    // The JSON the web page's crispStatus() returns.
    let json: serde_json::Value = serde_json::from_str(&h.state().status_json()).expect("JSON");
    assert_eq!(json["pip"]["frame"], 3);
    assert_eq!(json["runs"].as_array().map(Vec::len), Some(s.runs.len()));
}

#[test]
fn the_training_config_exports_as_toml_that_reads_back() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut h = harness_with(AppState { task: crisp_env::TaskKind::Pick, work_dir: dir.path().to_path_buf(), ..AppState::default() });
    h.state_mut().export_config();
    let config = h.state().train_config();
    let path = dir.path().join(format!("train-{}-{}.toml", config.task.name, config.method));
    assert_eq!(h.state().last_notice(), Some(format!("wrote {}", path.display()).as_str()));
    let back = crisp::config::TrainConfig::from_file(&path, &crisp::config::TrainConfig::default()).expect("reads back");
    assert_eq!(&back, h.state().train_config());
}

#[test]
fn the_training_tab_compares_a_committed_results_folder_by_method() {
    let mut h = harness();
    h.get_by_label(Tab::Training.label()).click();
    h.run_ok();
    h.get_by_label("Compare a results folder").click();
    h.run_ok();
    let folder = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/results/protocol");
    h.state_mut().compare.open(folder.display().to_string(), None);
    step_until(&mut h, Duration::from_mins(1), "the folder's read", |app| !app.compare.reading());
    let summary = h.state().compare.summary();
    assert!(summary.contains("runs in") && summary.ends_with("test_success"), "{summary}");
    h.get_by_label("Open results folder");
    h.get_by_label("against env steps");
    // Another column re-reads the curves.
    h.state_mut().compare.open(folder.display().to_string(), Some("success_final".to_owned()));
    step_until(&mut h, Duration::from_mins(1), "the folder's read", |app| !app.compare.reading());
    assert!(h.state().compare.summary().ends_with("success_final"), "{}", h.state().compare.summary());
    // A folder with no runs says so.
    let empty = tempfile::tempdir().expect("tempdir");
    h.state_mut().compare.open(empty.path().display().to_string(), None);
    step_until(&mut h, Duration::from_mins(1), "the folder's read", |app| !app.compare.reading());
    assert!(h.state().compare.summary().contains("no run folders"), "{}", h.state().compare.summary());
}

#[test]
fn figures_of_a_scene_the_curriculum_and_the_success_curves_are_written_as_svg_pdf_and_png() {
    let dir = tempfile::tempdir().expect("tempdir");
    let state = AppState { work_dir: dir.path().to_path_buf(), ..AppState::default() };
    let mut h = harness_with(state);
    step_until(&mut h, Duration::from_mins(1), "the bundled demos", |app| !app.loading_demos());
    // The curriculum tab draws the bundled run's scene with its numbered subgoals.
    h.get_by_label(Tab::Curriculum.label()).click();
    h.run_ok();
    for (format, magic) in [("SVG", &b"<svg"[..]), ("PDF", &b"%PDF-"[..]), ("PNG", &b"\x89PNG"[..])] {
        for panel in ["Scene panel", "Curriculum histograms", "Success curves"] {
            h.get_by_label("Export").click();
            h.run_ok();
            h.get_by_label(format).click();
            h.run_ok();
            h.get_by_label(panel).click();
            // The scene's figure is made while the view draws and delivered the frame after.
            h.run_ok();
            h.run_ok();
            let notice = h.state().last_notice().unwrap_or_default().to_owned();
            assert!(notice.starts_with("wrote "), "{panel} as {format}: {notice}");
        }
        let ext = format.to_lowercase();
        let mut written: Vec<String> =
            std::fs::read_dir(dir.path()).expect("dir").map(|e| e.expect("entry").file_name().to_string_lossy().into_owned()).filter(|n| n.ends_with(&format!(".{ext}"))).collect();
        written.sort();
        assert_eq!(
            written,
            [format!("figure-curriculum-bundled_maze_run.{ext}"), format!("figure-maze-curriculum.{ext}"), format!("figure-success.{ext}")]
                .map(|n| n.replace("bundled_maze_run", &bundled_stem())),
            "{ext}"
        );
        for name in &written {
            let bytes = std::fs::read(dir.path().join(name)).expect("read");
            assert!(bytes.starts_with(magic), "{name}");
        }
    }
    // Light by default: the scene figure's background is white, and its legend names the walls
    // and the subgoals.
    let svg = std::fs::read_to_string(dir.path().join("figure-maze-curriculum.svg")).expect("svg");
    assert!(svg.contains("fill=\"#FFFFFF\""));
    let text = |word: &str| svg.split("</text>").any(|t| t.rsplit('>').next().map(str::trim) == Some(word));
    assert!(text("walls") && text("subgoals"), "legend");
}

/// The bundled run's name as an export file name stem.
fn bundled_stem() -> String {
    let h = harness();
    h.state().runs().first().map(|r| r.name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()).expect("a bundled run")
}
