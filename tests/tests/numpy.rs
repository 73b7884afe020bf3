//! `NumPy` reads our demo files: the format is what the docs say, for an independent reader.
//!
//! Needs a Python with numpy: the venv `.ci/setup` makes (`bash scripts/test.sh` runs it), or
//! `CRISP_PYTHON`.

use std::process::Command;

use crisp_expert::{DemoSet, Episode};

mod common;
use common::{INSTALL_HINT, python};

fn run_python(script: &str, args: &[&std::path::Path]) -> String {
    let out = Command::new(python()).arg("-c").arg(script).args(args).output().unwrap_or_else(|e| panic!("cannot start `{}` ({e}): {INSTALL_HINT}", python()));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("No module named 'numpy'"), "numpy is not installed for `{}`: {INSTALL_HINT}", python());
    assert!(out.status.success(), "python failed:\n{stderr}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn numpy_loads_a_written_demo_file_with_the_documented_layout() {
    // Values that encode their own position, so numpy can check every element.
    let episode = |layout: u64, len: usize| Episode {
        layout,
        observations: (0..=len).map(|t| (0..124).map(|d| layout as f32 * 1000.0 + t as f32 * 10.0 + d as f32 * 0.5).collect()).collect(),
        achieved_goals: (0..=len).map(|t| vec![t as f32, layout as f32, 0.05]).collect(),
        desired_goals: (0..=len).map(|_| vec![0.85, 0.25, 0.05]).collect(),
        actions: (0..len).map(|t| vec![t as f32 * 0.125, -0.5, 0.0, layout as f32]).collect(),
    };
    let set = DemoSet {
        task: "maze".into(),
        generator: "rrt".into(),
        generator_seed: 1234,
        obs_dim: 124,
        goal_dim: 3,
        action_dim: 4,
        episodes: vec![episode(3, 5), episode(17, 2), episode(250, 7)],
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("demos.npz");
    set.save(&path).expect("save");

    let script = r#"
import sys
import numpy as np
f = np.load(sys.argv[1])
assert sorted(f.files) == sorted(["format_version", "task", "generator", "generator_seed", "layout",
    "lengths", "observations", "achieved_goals", "desired_goals", "actions"]), f.files
assert f["format_version"].dtype == np.int64 and int(f["format_version"]) == 1
assert str(f["task"]) == "maze" and str(f["generator"]) == "rrt"
assert f["generator_seed"].dtype == np.uint64 and int(f["generator_seed"]) == 1234
assert f["layout"].tolist() == [3, 17, 250] and f["layout"].dtype == np.int64
lengths = f["lengths"]
assert lengths.tolist() == [5, 2, 7]
obs, ag, dg, act = f["observations"], f["achieved_goals"], f["desired_goals"], f["actions"]
assert obs.dtype == np.float32 and act.dtype == np.float32
assert obs.shape == (3, 8, 124), obs.shape
assert ag.shape == (3, 8, 3) and dg.shape == (3, 8, 3)
assert act.shape == (3, 7, 4), act.shape
for i, (layout, n) in enumerate(zip(f["layout"], lengths)):
    t = np.arange(n + 1)[:, None]
    d = np.arange(124)[None, :]
    np.testing.assert_array_equal(obs[i, : n + 1], (layout * 1000.0 + t * 10.0 + d * 0.5).astype(np.float32))
    assert not obs[i, n + 1 :].any(), "zero padding"
    np.testing.assert_array_equal(ag[i, : n + 1, 0], np.arange(n + 1))
    np.testing.assert_array_equal(dg[i, : n + 1], np.tile([0.85, 0.25, 0.05], (n + 1, 1)).astype(np.float32))
    np.testing.assert_array_equal(act[i, :n, 0], (np.arange(n) * 0.125).astype(np.float32))
    np.testing.assert_array_equal(act[i, :n, 3], np.full(n, layout, dtype=np.float32))
print("ok", obs.shape, act.shape)
"#;
    let out = run_python(script, &[&path]);
    assert!(out.starts_with("ok (3, 8, 124) (3, 7, 4)"), "{out}");
}

#[test]
fn numpy_reads_the_bundled_maze_demos() {
    // Read at run time: a test binary reused from a build cache may come from another checkout.
    let bundled = &std::path::PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").into())).join("../assets/demos/maze.npz");
    let script = r#"
import sys
import numpy as np
f = np.load(sys.argv[1])
obs, act, lengths = f["observations"], f["actions"], f["lengths"]
assert str(f["task"]) == "maze" and obs.shape[0] == 100 and obs.shape[2] == 126 and act.shape[2] == 4
# The wall grid is binary, the gripper stays at its fixed height, every demo ends at its goal.
for i, n in enumerate(lengths):
    grid = obs[i, : n + 1, 3:124]
    assert set(np.unique(grid)) <= {0.0, 1.0}
    assert np.allclose(obs[i, : n + 1, 2], 0.05)
    final = f["achieved_goals"][i, n]
    assert np.linalg.norm(final - f["desired_goals"][i, n]) <= 0.05
print("ok", int(lengths.sum()))
"#;
    let out = run_python(script, &[bundled]);
    assert!(out.starts_with("ok "), "{out}");
}
