//! The first workbench window, driven by its labels (`egui_kittest`, no GPU needed).

use crisp_workbench::{AppState, WorkbenchApp};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

fn harness(state: AppState) -> Harness<'static, WorkbenchApp> {
    let mut harness = Harness::builder().with_size(egui::vec2(1200.0, 800.0)).build_eframe(move |_cc| WorkbenchApp::with_state(state));
    // A saved demo file loads on a thread, and the demos' replay check runs on another: step
    // until both are done.
    let t0 = std::time::Instant::now();
    while harness.state().demos_checking() || harness.state().loading_demos() {
        assert!(t0.elapsed() < std::time::Duration::from_mins(2), "timed out waiting for the demos");
        std::thread::sleep(std::time::Duration::from_millis(20));
        harness.step();
    }
    harness.run();
    harness
}

#[test]
fn opens_on_the_bundled_maze_demos() {
    let harness = harness(AppState::default());
    assert!(harness.state().load_error().is_none());
    assert_eq!(harness.state().demos().map(|d| d.episodes.len()), Some(100));
    harness.get_by_label("100 demos of `maze` (generator rrt, seed 0); 100 replay to the goal");
    harness.get_by_label("Layout");
}

#[test]
fn clicking_a_demo_selects_its_layout() {
    let mut harness = harness(AppState::default());
    let label = {
        let demos = harness.state().demos().expect("bundled demos");
        let e = &demos.episodes[7];
        format!("demo {:>3}  layout {:>3}  {:>3} steps  ok", 7, e.layout, e.len())
    };
    harness.get_by_label(&label).click();
    harness.run();
    assert_eq!(harness.state().state().selected_demo, Some(7));
    assert_eq!(harness.state().state().layout, 7);
}

#[test]
fn a_bad_saved_demo_path_shows_the_error_and_falls_back_to_the_bundled_demos() {
    let dir = tempfile_dir();
    let bad = dir.join("bad.npz");
    std::fs::write(&bad, b"not an npz").expect("write");
    let state = AppState { demo_path: Some(bad.clone()), ..AppState::default() };
    let harness = harness(state);
    let err = harness.state().load_error().expect("an error is shown");
    assert!(err.contains("bad.npz") && err.contains("not a valid .npz archive"), "{err}");
    harness.get_by_label_contains("Could not load:");
    assert_eq!(harness.state().demos().map(|d| d.episodes.len()), Some(100));
}

fn tempfile_dir() -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("crisp-workbench-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}
