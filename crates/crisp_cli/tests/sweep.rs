//! `crisp sweep` end to end: plan, run locally, status, collect, Slurm scripts, and a run
//! stopped by SIGTERM that resumes to the uninterrupted run.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn crisp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_crisp"))
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "exit {:?}\nstdout: {}\nstderr: {}", o.status.code(), String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Small networks and a short budget on the maze, as a sweep's `[config]`.
const SMALL: &str = "[config]\ntask = { demo_count = 3 }\nbudget = { updates_per_epoch = 2, batch_size = 32, expert_batch = 16, expert_rl_rows = 8, eval_every = 2, eval_episodes = 2 }\nhigh = { hidden = [16] }\nlow = { hidden = [16] }\nregularizer = { discriminator = { hidden = [16] } }\n";

fn plan(dir: &Path, name: &str, body: &str) -> PathBuf {
    let file = dir.join(format!("{name}.sweep.toml"));
    std::fs::write(&file, format!("name = \"{name}\"\n{body}\n{SMALL}")).expect("write");
    let out = dir.join(name);
    let text = ok(&crisp().args(["sweep", "plan"]).arg(&file).arg("--out").arg(&out).output().expect("runs"));
    assert!(text.contains("planned"), "{text}");
    // Planning again changes nothing.
    let again = ok(&crisp().args(["sweep", "plan"]).arg(&file).arg("--out").arg(&out).output().expect("runs"));
    assert!(again.contains("already holds this plan"), "{again}");
    out
}

/// metrics.csv without the throughput columns, which depend on the machine's load.
fn rows(run: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(run.join("metrics.csv")).expect("metrics");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let timing: Vec<usize> = header.iter().enumerate().filter(|(_, h)| h.ends_with("_per_s")).map(|(i, _)| i).collect();
    lines.map(|l| l.split(',').enumerate().map(|(i, v)| if timing.contains(&i) { "" } else { v }).collect::<Vec<_>>().join(",")).collect()
}

#[test]
fn a_sweep_runs_locally_shows_a_forced_failure_as_failed_and_collects_the_finished_runs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let body = "tasks = [\"maze\"]\nmethods = [\"bc\", \"dac\"]\nseeds = [0]\nepochs = 2\n\
        [[variant]]\nname = \"ok\"\n\
        [[variant]]\nname = \"broken\"\nconfig = { task = { demos = \"/nonexistent/demos.npz\" } }\n\
        [[eval]]\nname = \"train\"\ninstances = \"0..3\"\n";
    let sweep = plan(dir.path(), "grid", body);
    let local = crisp().args(["sweep", "local"]).arg(&sweep).args(["-j", "2"]).output().expect("runs");
    assert_eq!(local.status.code(), Some(1), "the broken variant fails: {}", String::from_utf8_lossy(&local.stderr));
    let stderr = String::from_utf8_lossy(&local.stderr);
    assert!(stderr.contains("2 of the runs failed") && stderr.contains("maze/broken/bc-seed0") && stderr.contains("maze/broken/dac-seed0"), "{stderr}");
    let status = ok(&crisp().args(["sweep", "status"]).arg(&sweep).output().expect("runs"));
    assert!(status.starts_with("sweep grid: 4 runs: 2 done, 0 running, 2 failed, 0 missing"), "{status}");
    assert!(status.contains("failed      2 maze/broken/bc-seed0") && status.contains("nonexistent"), "{status}");
    for id in ["maze/ok/bc-seed0", "maze/ok/dac-seed0"] {
        let run = sweep.join("runs").join(id);
        for f in ["DONE", "result.json", "config.toml", "metrics.csv", "history.jsonl", "recording.rrd", "checkpoints/latest"] {
            assert!(run.join(f).exists(), "{id}: {f}");
        }
        assert!(!run.join("RUNNING").exists() && !run.join(".lock").exists(), "{id}");
        let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(run.join("result.json")).expect("result")).expect("json");
        assert_eq!(result["exit_status"], 0);
        assert_eq!(result["epochs"], 2);
        assert_eq!(result["evals"][0]["name"], "train");
        assert_eq!(result["evals"][0]["instances"], serde_json::json!([0, 3]));
        assert!(result["evals"][0]["success_final"].is_number() && result["env_steps"].is_number());
        assert!(result["git_commit"].as_str().is_some_and(|c| !c.is_empty()) && result["host"].as_str().is_some_and(|h| !h.is_empty()));
        assert_eq!(rows(&run).len(), 2);
    }
    let failed = sweep.join("runs/maze/broken/bc-seed0");
    assert!(failed.join("FAILED").is_file());
    let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(failed.join("result.json")).expect("result")).expect("json");
    assert_eq!(result["exit_status"], 1);
    // A done run is not run again.
    let again = ok(&crisp().args(["sweep", "run"]).arg(&sweep).args(["--index", "0"]).output().expect("runs"));
    assert!(again.contains("done already"), "{again}");

    let collected = ok(&crisp().args(["sweep", "collect"]).arg(&sweep).output().expect("runs"));
    assert!(collected.contains("collected 2 of 4 runs"), "{collected}");
    let summary = std::fs::read_to_string(sweep.join("summary.csv")).expect("summary");
    assert_eq!(summary.lines().count(), 5);
    assert!(summary.lines().any(|l| l.starts_with("maze/broken/bc-seed0,maze,broken,bc,0,failed,2,")), "{summary}");
    let curves = std::fs::read_to_string(sweep.join("curves.csv")).expect("curves");
    // The evaluated epochs, one seed each.
    let flat: Vec<Vec<&str>> = curves.lines().map(|l| l.split(',').collect()).filter(|c: &Vec<&str>| c[..4] == ["maze", "ok", "dac", "test_success"]).collect();
    assert!(!flat.is_empty() && flat.iter().all(|c| c.len() == 13 && c[6] == "1"), "{curves}");
    assert!(!curves.contains("broken"), "{curves}");
    for f in ["config.toml", "metrics.csv", "wall_seconds", "eval_train.json", "result.json"] {
        assert!(sweep.join("results/maze-ok/bc-seed0").join(f).is_file(), "{f}");
    }

    // A Slurm job array of every run, and of the ones not done.
    let slurm = |extra: &[&str]| {
        crisp().args(["sweep", "slurm"]).arg(&sweep).args(["--partition", "debug", "--time", "00:10:00", "--max-parallel", "2"]).args(extra).output().expect("runs")
    };
    ok(&slurm(&[]));
    let script = std::fs::read_to_string(sweep.join("job.sbatch")).expect("script");
    assert!(script.contains("#SBATCH --array=0-3%2\n") && script.contains("sweep run") && script.contains("--index \"$SLURM_ARRAY_TASK_ID\""), "{script}");
    let text = ok(&slurm(&["--only-missing"]));
    assert!(text.contains("2 array tasks (2-3)"), "{text}");
    let bad = crisp().args(["sweep", "slurm"]).arg(&sweep).args(["--partition", "debug", "--time", "ten minutes"]).output().expect("runs");
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--time"));
    // A manifest that is not there is named.
    let none = crisp().args(["sweep", "status"]).arg(dir.path().join("nowhere")).output().expect("runs");
    assert_eq!(none.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&none.stderr).contains("crisp sweep plan"));
}

/// Waits until `run/metrics.csv` has `rows` epochs.
fn wait_for_rows(run: &Path, rows: usize, child: &mut std::process::Child) {
    let t0 = std::time::Instant::now();
    loop {
        let n = std::fs::read_to_string(run.join("metrics.csv")).map_or(0, |t| t.lines().count().saturating_sub(1));
        if n >= rows {
            return;
        }
        assert!(child.try_wait().expect("wait").is_none(), "the run ended before epoch {rows}");
        assert!(t0.elapsed().as_secs() < 600, "no epoch {rows} after 10 minutes");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

fn sigterm(child: &std::process::Child) {
    rustix::process::kill_process(rustix::process::Pid::from_child(child), rustix::process::Signal::TERM).expect("SIGTERM");
}

#[test]
fn sigterm_stops_a_run_with_a_checkpoint_exit_143_and_the_resumed_run_matches_the_uninterrupted_one() {
    let dir = tempfile::tempdir().expect("tempdir");
    let body = "tasks = [\"maze\"]\nmethods = [\"crisp-irl\"]\nseeds = [4]\nepochs = 14\ncheckpoint_every = 100\n[[eval]]\nname = \"train\"\ninstances = \"0..2\"\n";
    let whole = plan(dir.path(), "whole", body);
    ok(&crisp().args(["sweep", "run"]).arg(&whole).args(["--index", "0"]).output().expect("runs"));
    let stopped = plan(dir.path(), "stopped", body);
    let run = stopped.join("runs/maze/default/crisp-irl-seed4");
    let mut child =
        crisp().args(["sweep", "run"]).arg(&stopped).args(["--index", "0"]).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped()).spawn().expect("spawns");
    wait_for_rows(&run, 4, &mut child);
    sigterm(&child);
    let out = child.wait_with_output().expect("ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(143), "{stderr}");
    assert!(stderr.contains("stopped by a signal at epoch") && stderr.contains("crisp sweep run"), "{stderr}");
    // Between the two: a checkpoint (though checkpoint_every is 100), no marker but the time.
    assert!(run.join("checkpoints/latest").exists());
    assert!(!run.join("DONE").exists() && !run.join("RUNNING").exists() && !run.join("FAILED").exists());
    let status = ok(&crisp().args(["sweep", "status"]).arg(&stopped).output().expect("runs"));
    assert!(status.contains("1 missing") && status.contains("resumes from its checkpoint"), "{status}");
    let epochs_then = rows(&run).len();
    assert!((4..14).contains(&epochs_then), "{epochs_then} epochs at the stop");
    ok(&crisp().args(["sweep", "run"]).arg(&stopped).args(["--index", "0"]).output().expect("runs"));
    let whole_run = whole.join("runs/maze/default/crisp-irl-seed4");
    assert_eq!(rows(&run), rows(&whole_run), "metrics.csv after a stop at epoch {epochs_then}");
    let evals = |r: &Path| {
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(r.join("result.json")).expect("result")).expect("json");
        (v["evals"][0]["success_ever"].clone(), v["evals"][0]["success_final"].clone(), v["env_steps"].clone())
    };
    assert_eq!(evals(&run), evals(&whole_run));

    // Plain `crisp train` stops the same way.
    let out_dir = dir.path().join("train");
    let config = dir.path().join("small.toml");
    std::fs::write(&config, format!("version = 2\n{}", SMALL.trim_start_matches("[config]\n"))).expect("write");
    let mut child = crisp()
        .args(["train", "--task", "maze", "--method", "crisp-irl", "--epochs", "200", "--no-recording", "--checkpoint-every", "0", "--config"])
        .arg(&config)
        .arg("--out")
        .arg(&out_dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawns");
    wait_for_rows(&out_dir, 2, &mut child);
    sigterm(&child);
    let out = child.wait_with_output().expect("ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(143), "{stderr}");
    assert!(stderr.contains("crisp train --resume"), "{stderr}");
    assert!(out_dir.join("checkpoints/latest").exists());
}
