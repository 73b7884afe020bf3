//! The `crisp` binary end to end: what a user types, what they see, the exit codes.

use std::process::Command;

fn crisp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_crisp"))
}

#[test]
fn demos_then_inspect() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("maze.npz");
    let run = crisp().args(["demos", "--task", "maze", "--count", "8", "--seed", "3", "--out"]).arg(&out).output().expect("runs");
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&run.stderr));
    assert!(stdout.contains("8 of 8 attempts reached the goal; 0 failed"), "{stdout}");

    let again = dir.path().join("again.npz");
    let status = crisp().args(["demos", "--task", "maze", "--count", "8", "--seed", "3", "--out"]).arg(&again).output().expect("runs");
    assert!(status.status.success());
    assert_eq!(std::fs::read(&out).expect("file"), std::fs::read(&again).expect("file"), "same seed, same bytes");

    let inspect = crisp().arg("inspect").arg(&out).arg("--episodes").output().expect("runs");
    let text = String::from_utf8_lossy(&inspect.stdout);
    assert!(inspect.status.success(), "{text}");
    assert!(text.contains("episodes    8"), "{text}");
    assert!(text.contains("observation 126 / goal 3 / action 4"), "{text}");
    assert!(text.contains("replay      8/8 reach the goal"), "{text}");
    assert_eq!(text.matches(" success ").count(), 8, "{text}");
}

fn assert_one_line_error(args: &[&str], code: i32, needle: &str) {
    let run = crisp().args(args).output().expect("runs");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(code), "{args:?}: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line, no backtrace: {stderr}");
    assert!(stderr.contains(needle), "{args:?}: {stderr}");
}

#[test]
fn wrong_arguments_and_bad_files_exit_non_zero_with_one_line() {
    assert_one_line_error(&["demos", "--task", "pinball", "--out", "x.npz"], 2, "unknown task \"pinball\"");
    assert_one_line_error(&["demos", "--task", "maze"], 2, "--out");
    assert_one_line_error(&["frobnicate"], 2, "frobnicate");
    assert_one_line_error(&["demos", "--task", "maze", "--count", "0", "--out", "x.npz"], 1, "--count must be at least 1");
    assert_one_line_error(&["inspect", "/no/such/file.npz"], 1, "/no/such/file.npz");
    // A demo file that cannot be written is refused before any demo is generated.
    assert_one_line_error(&["demos", "--task", "maze", "--out", "/no/such/folder/maze.npz"], 1, "the folder /no/such/folder does not exist");
    assert_one_line_error(&["demos", "--task", "maze", "--out", "/tmp"], 1, "is a folder");

    let dir = tempfile::tempdir().expect("tempdir");
    let empty = dir.path().join("empty.npz");
    std::fs::write(&empty, b"").expect("write");
    let p = empty.display().to_string();
    assert_one_line_error(&["inspect", &p], 1, "the file is empty");
    let junk = dir.path().join("junk.npz");
    std::fs::write(&junk, b"PK\x03\x04 truncated").expect("write");
    let p = junk.display().to_string();
    assert_one_line_error(&["inspect", &p], 1, "not a valid .npz archive");
}

/// Trains one epoch of small networks (`[high]` and `[low]` of 16 units after `head`, the config
/// file's first lines) with `args` into `dir/run`, and returns that folder.
fn train_small(dir: &std::path::Path, head: &str, args: &[&str]) -> std::path::PathBuf {
    let config = dir.join("small.toml");
    std::fs::write(&config, format!("{head}[high]\nhidden = [16]\n[low]\nhidden = [16]\n")).expect("write");
    let out = dir.join("run");
    let run = crisp()
        .arg("train")
        .args(args)
        .args(["--epochs", "1", "--no-recording", "--checkpoint-every", "0", "--config"])
        .arg(&config)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    out
}

#[test]
fn a_partial_config_changes_its_fields_of_the_task_preset_and_a_bad_one_is_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = train_small(dir.path(), "eval_episodes = 2\n", &["--task", "rope", "--method", "flat"]);
    let resolved = std::fs::read_to_string(out.join("config.toml")).expect("resolved config");
    for line in ["name = \"rope\"", "eval_episodes = 2", "psi = 0.005", "reach_budget = 5", "period = 100", "grid_scale = 0.03", "hidden = [16]"] {
        assert!(resolved.contains(line), "{line:?} missing from\n{resolved}");
    }
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "psy = 0.01\n").expect("write");
    let p = bad.display().to_string();
    assert_one_line_error(&["train", "--config", &p, "--out", &dir.path().join("x").display().to_string()], 1, "bad.toml: invalid config: unknown field `psy`");
}

/// A run's own config.toml reruns that run: flags not given never override the file, flags given
/// always do.
#[test]
fn a_config_file_keeps_its_task_method_and_seed_unless_a_flag_is_given() {
    let dir = tempfile::tempdir().expect("tempdir");
    let train = |args: &[&str], out: &std::path::Path| {
        let run = crisp().args(["train", "--epochs", "1", "--no-recording", "--checkpoint-every", "0"]).args(args).arg("--out").arg(out).output().expect("runs");
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
        std::fs::read_to_string(out.join("config.toml")).expect("resolved config")
    };
    let first = dir.path().join("first");
    train(&["--task", "pick", "--method", "hier", "--seed", "5"], &first);
    let config = first.join("config.toml").display().to_string();
    let again = train(&["--config", &config], &dir.path().join("again"));
    for line in ["name = \"pick\"", "method = \"hier\"", "seed = 5"] {
        assert!(again.contains(line), "{line:?} missing from\n{again}");
    }
    let overridden = train(&["--config", &config, "--seed", "6"], &dir.path().join("overridden"));
    assert!(overridden.contains("seed = 6") && overridden.contains("method = \"hier\""), "{overridden}");
}

/// `--preset authors` trains under the authors' protocol, and `crisp eval --json` reports both
/// success rules on any instances.
#[test]
fn the_authors_preset_trains_and_eval_json_reports_both_rules() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = train_small(dir.path(), "version = 2\n[budget]\neval_episodes = 2\n", &["--task", "pick", "--method", "hier", "--preset", "authors"]);
    let resolved = std::fs::read_to_string(out.join("config.toml")).expect("resolved config");
    for line in [
        "success_rule = \"final\"",
        "low_stop_on_reach = false",
        "observation = \"authors9\"",
        "random_eps = 0.0",
        "noise_eps = 0.0",
        "bc_reduction = \"sum\"",
        "disc_policy_states = \"replay\"",
        "hidden = [16]",
    ] {
        assert!(resolved.contains(line), "{line:?} missing from\n{resolved}");
    }
    let header = std::fs::read_to_string(out.join("metrics.csv")).expect("metrics");
    assert!(header.lines().next().expect("header").ends_with(",success_ever,success_final"), "{header}");
    for (instances, range) in [("train", [0, 100]), ("test", [100, 200]), ("val", [200, 300]), ("5..8", [5, 8])] {
        let eval = crisp().args(["eval", "--json", "--episodes", "3", "--instances", instances, "--checkpoint"]).arg(&out).output().expect("runs");
        assert!(eval.status.success(), "{}", String::from_utf8_lossy(&eval.stderr));
        let report: serde_json::Value = serde_json::from_slice(&eval.stdout).expect("one JSON object");
        assert_eq!(report["instances"], serde_json::json!(range), "{report}");
        assert_eq!(report["success_rule"], "final");
        for key in ["success_ever", "success_final", "success"] {
            let v = report[key].as_f64().unwrap_or(-1.0);
            assert!((0.0..=1.0).contains(&v), "{key}: {report}");
        }
        assert!(report["success_final"].as_f64() <= report["success_ever"].as_f64(), "held at the end implies reached: {report}");
    }
    let p = out.display().to_string();
    assert_one_line_error(&["eval", "--checkpoint", &p, "--instances", "training"], 1, "--instances \"training\"");
    assert_one_line_error(&["eval", "--checkpoint", &p, "--instances", "9..3"], 1, "the range is empty");
    assert_one_line_error(&["eval", "--checkpoint", &p, "--instances", "0..18446744073709551615"], 1, "give --episodes");
    assert_one_line_error(&["eval", "--checkpoint", &p, "--episodes", "0"], 1, "--episodes must be at least 1");
    assert_one_line_error(&["train", "--preset", "theirs", "--out", &dir.path().join("x").display().to_string()], 2, "unknown preset \"theirs\"");
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "version = 2\n[protocol]\nsuccess_rule = \"sometimes\"\n").expect("write");
    assert_one_line_error(&["train", "--config", &bad.display().to_string(), "--out", &dir.path().join("y").display().to_string()], 1, "success_rule");
}

/// A run folder has one writer, never mixes two runs, keeps its logs in step with its
/// checkpoints, and keeps the newest checkpoints asked for.
#[test]
fn a_run_folder_is_locked_refuses_a_second_run_and_resumes_without_losing_or_doubling_epochs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let config = dir.path().join("small.toml");
    std::fs::write(&config, "[high]\nhidden = [16]\n[low]\nhidden = [16]\n").expect("write");
    let out = dir.path().join("run");
    let train = |args: &[&str]| {
        // A resumed run takes its own config.
        let fresh: &[&std::ffi::OsStr] = if args.contains(&"--resume") { &[] } else { &["--method".as_ref(), "flat".as_ref(), "--config".as_ref(), config.as_os_str()] };
        crisp().args(["train", "--no-recording", "--checkpoint-every", "1"]).args(fresh).args(args).arg("--out").arg(&out).output().expect("runs")
    };
    let rows = || std::fs::read_to_string(out.join("metrics.csv")).expect("metrics").lines().skip(1).map(|l| l.split(',').next().unwrap_or("").to_owned()).collect::<Vec<_>>();
    let first = train(&["--epochs", "3", "--keep-last", "2"]);
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    assert_eq!(rows(), ["1", "2", "3"]);
    let kept: Vec<String> = std::fs::read_dir(out.join("checkpoints"))
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("epoch-"))
        .collect();
    let mut kept = kept;
    kept.sort();
    assert_eq!(kept, ["epoch-000002", "epoch-000003"], "--keep-last 2");
    assert!(!out.join(".lock").exists(), "the lock goes with the run");

    // A fresh run into the folder is refused; it would mix two runs.
    let again = train(&["--epochs", "3"]);
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert_eq!(again.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("already holds a run") && stderr.contains("--resume"), "{stderr}");
    assert_eq!(rows(), ["1", "2", "3"], "nothing of the old run changed");

    // Resuming a finished run trains nothing; raising --epochs goes on from the checkpoint.
    let done = train(&["--resume"]);
    assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
    assert!(String::from_utf8_lossy(&done.stdout).contains("nothing to train"), "{}", String::from_utf8_lossy(&done.stdout));
    assert_eq!(rows(), ["1", "2", "3"], "no extra epoch");
    let more = train(&["--resume", "--epochs", "4"]);
    assert!(more.status.success(), "{}", String::from_utf8_lossy(&more.stderr));
    assert_eq!(rows(), ["1", "2", "3", "4"]);

    // A second writer is refused while the lock's process runs (this test's own pid stands in
    // for a live run); a lock whose process is gone is taken over.
    std::fs::write(out.join(".lock"), format!("{}\n", std::process::id())).expect("lock");
    let locked = train(&["--resume", "--epochs", "5"]);
    let stderr = String::from_utf8_lossy(&locked.stderr);
    assert_eq!(locked.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("is in use by process") && stderr.contains(".lock"), "{stderr}");
    std::fs::write(out.join(".lock"), "4294967294\n").expect("stale lock");
    let taken = train(&["--resume", "--epochs", "5"]);
    assert!(taken.status.success(), "{}", String::from_utf8_lossy(&taken.stderr));
    assert_eq!(rows(), ["1", "2", "3", "4", "5"]);
}

/// `crisp eval --hand-made-low` scores a hierarchy's high level over the task's hand-made
/// primitive (the fidelity ladder's S4c) and says so; a flat run has no low level to replace.
#[test]
fn eval_can_put_the_hand_made_primitive_under_a_trained_high_level() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = train_small(dir.path(), "", &["--task", "maze", "--method", "hier"]);
    let eval = crisp().args(["eval", "--instances", "0..2", "--hand-made-low", "--json", "--checkpoint"]).arg(&run).output().expect("runs");
    let stdout = String::from_utf8_lossy(&eval.stdout);
    assert!(eval.status.success(), "{}", String::from_utf8_lossy(&eval.stderr));
    let report: serde_json::Value = serde_json::from_str(stdout.trim()).expect("json");
    assert_eq!(report["low_level"], "hand-made: straight line (RAPS maze primitive)", "{report}");
    assert_eq!(report["episodes"], 2);
    let flat = tempfile::tempdir().expect("tempdir");
    let run = train_small(flat.path(), "", &["--task", "maze", "--method", "flat"]);
    let p = run.display().to_string();
    assert_one_line_error(&["eval", "--instances", "0..2", "--hand-made-low", "--checkpoint", &p], 1, "flat: it has no low level to replace");
}

/// `crisp train` killed with SIGKILL at seeded random moments, and resumed each time, ends with
/// the same `metrics.csv` as a run never interrupted (row for row, throughput aside), the same
/// number of `history.jsonl` lines, and no temporary file or directory left behind.
#[test]
fn a_run_killed_again_and_again_resumes_to_the_uninterrupted_run() {
    use rand::{Rng, SeedableRng};
    let dir = tempfile::tempdir().expect("tempdir");
    let config = dir.path().join("small.toml");
    std::fs::write(&config, "version = 2\n[task]\ndemo_count = 3\n[budget]\nupdates_per_epoch = 2\nbatch_size = 32\nexpert_batch = 16\nexpert_rl_rows = 8\neval_every = 3\neval_episodes = 2\n[high]\nhidden = [16]\n[low]\nhidden = [16]\n[regularizer.discriminator]\nhidden = [16]\n").expect("write");
    let epochs = "12";
    let train = |out: &std::path::Path, resume: bool| {
        let mut c = crisp();
        c.args(["train", "--no-recording", "--checkpoint-every", "1", "--epochs", epochs]);
        if resume {
            c.arg("--resume");
        } else {
            c.args(["--task", "maze", "--method", "crisp-irl", "--seed", "4", "--config"]).arg(&config);
        }
        c.arg("--out").arg(out).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped());
        c
    };
    let whole = dir.path().join("whole");
    let t0 = std::time::Instant::now();
    let run = train(&whole, false).output().expect("runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    // Kills land anywhere in the first half of a run's time: startup, epochs, checkpoints.
    let wall = u64::try_from(t0.elapsed().as_millis()).unwrap_or(u64::MAX).max(200);

    let killed = dir.path().join("killed");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (mut kills, mut finished) = (0, false);
    for _ in 0..40 {
        let resume = killed.join("checkpoints/latest").exists();
        let mut child = train(&killed, resume).spawn().expect("spawns");
        if kills < 6 {
            std::thread::sleep(std::time::Duration::from_millis(rng.random_range(wall / 20..wall / 2)));
            if child.try_wait().expect("wait").is_none() {
                child.kill().expect("SIGKILL");
                child.wait().expect("reaped");
                kills += 1;
                continue;
            }
        }
        let status = child.wait_with_output().expect("ends");
        assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
        if kills >= 5 {
            finished = true;
            break;
        }
    }
    assert!(finished && kills >= 5, "{kills} kills, finished: {finished}");
    // Runs that ended before their kill leave the folder finished; resume once more to be sure.
    let last = train(&killed, true).output().expect("runs");
    assert!(last.status.success(), "{}", String::from_utf8_lossy(&last.stderr));

    let rows = |out: &std::path::Path| {
        let text = std::fs::read_to_string(out.join("metrics.csv")).expect("metrics");
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().expect("header").split(',').collect();
        let timing: Vec<usize> = header.iter().enumerate().filter(|(_, h)| h.ends_with("_per_s")).map(|(i, _)| i).collect();
        lines.map(|l| l.split(',').enumerate().map(|(i, v)| if timing.contains(&i) { "" } else { v }).collect::<Vec<_>>().join(",")).collect::<Vec<_>>()
    };
    assert_eq!(rows(&killed), rows(&whole), "metrics.csv after {kills} kills");
    let lines = |out: &std::path::Path| std::fs::read_to_string(out.join("history.jsonl")).expect("history").lines().count();
    assert_eq!(lines(&killed), lines(&whole));
    for d in [killed.clone(), killed.join("checkpoints")] {
        let left: Vec<String> = std::fs::read_dir(&d)
            .expect("dir")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .filter(|n| std::path::Path::new(n).extension().is_some_and(|x| x == "tmp" || x == "old") || n == ".lock")
            .collect();
        assert!(left.is_empty(), "left in {}: {left:?}", d.display());
    }
}

/// Every crafted demo file of `tests/corpus/` is a one-line error naming the file, with
/// exit code 1: no panic (101), no abort.
#[test]
fn the_crafted_corpus_gives_one_line_errors() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/corpus");
    for e in std::fs::read_dir(root.join("npz")).expect("corpus") {
        let path = e.expect("entry").path();
        let p = path.display().to_string();
        assert_one_line_error(&["inspect", &p], 1, &p);
    }
    // Configs that once passed validation and then panicked or aborted are one-line errors.
    let out = tempfile::tempdir().expect("tempdir");
    for e in std::fs::read_dir(root.join("config")).expect("corpus") {
        let path = e.expect("entry").path();
        let (p, o) = (path.display().to_string(), out.path().join("run").display().to_string());
        assert_one_line_error(&["train", "--config", &p, "--epochs", "1", "--out", &o], 1, "invalid config");
    }
    // A run folder of one task resumed as another is refused.
    let dir = tempfile::tempdir().expect("tempdir");
    let run = train_small(dir.path(), "", &["--task", "maze", "--method", "flat"]);
    let p = run.display().to_string();
    assert_one_line_error(&["train", "--resume", "--task", "pick", "--epochs", "2", "--out", &p], 1, "disagree");
}

/// `--profile` writes where each epoch's time went; its phases add up to the epoch's total.
#[test]
fn train_profile_writes_each_epochs_seconds_per_phase() {
    let dir = tempfile::tempdir().expect("tempdir");
    // PIP rebuilds in epoch 1 (crisp-irl's first `D_g`), and the run's one epoch evaluates.
    let out = train_small(dir.path(), "version = 2\n[budget]\neval_episodes = 2\n", &["--task", "maze-easy", "--method", "crisp-irl", "--profile"]);
    let text = std::fs::read_to_string(out.join("profile.csv")).expect("profile.csv");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(crisp::trainer::EpochProfile::CSV_HEADER));
    let row: Vec<&str> = lines.next().expect("a row").split(',').collect();
    assert_eq!(lines.next(), None, "one epoch, one row");
    assert_eq!(row[0], "1");
    let v: Vec<f64> = row[1..].iter().map(|x| x.parse().unwrap_or_else(|e| panic!("{x}: {e}"))).collect();
    let [pip, rollout, update, low, high, eval, total] = v[..] else { panic!("{row:?}") };
    assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0), "{row:?}");
    assert!(pip > 0.0 && rollout > 0.0 && update > 0.0 && low > 0.0 && high > 0.0 && eval > 0.0, "every phase ran: {row:?}");
    assert!(low <= update + 1e-3 && high <= update + 1e-3, "the levels update inside the update phase: {row:?}");
    assert!((pip + rollout + update + eval - total).abs() < 1e-4, "{row:?}");
    // Without the flag there is no profile.
    let plain_dir = dir.path().join("plain");
    std::fs::create_dir(&plain_dir).expect("mkdir");
    let plain = train_small(&plain_dir, "", &["--task", "maze-easy", "--method", "flat"]);
    assert!(!plain.join("profile.csv").exists());
}

#[test]
fn export_writes_a_run_folder_as_mcap_and_rrd_and_names_a_missing_one() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = train_small(dir.path(), "", &["--task", "pick", "--method", "crisp-bc"]);
    let out = crisp().arg("export").arg(&run).arg("--mcap").output().expect("runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("run.mcap (1 epochs"), "{stdout}");
    let bytes = std::fs::read(run.join("run.mcap")).expect("the file");
    assert!(bytes.starts_with(b"\x89MCAP0\r\n"), "an MCAP file");
    let rrd = dir.path().join("out.rrd");
    let out = crisp().arg("export").arg(&run).args(["--rrd", "--out"]).arg(&rrd).output().expect("runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(std::fs::metadata(&rrd).expect("the recording").len() > 0);
    let missing = dir.path().join("nowhere").display().to_string();
    assert_one_line_error(&["export", &missing, "--mcap"], 1, "nowhere");
    assert_one_line_error(&["export", &run.display().to_string()], 2, "--mcap");
}

#[test]
fn figure_draws_a_run_and_a_results_folder_in_each_format_and_refuses_bad_flags_by_name() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = train_small(dir.path(), "version = 2\n[budget]\neval_episodes = 2\n", &["--task", "maze-easy", "--method", "crisp-irl"]);
    for (panel, file, magic) in [("success", "s.svg", &b"<svg"[..]), ("histograms", "h.pdf", &b"%PDF-"[..]), ("scene", "c.png", &b"\x89PNG"[..])] {
        let out_path = dir.path().join(file);
        let out = crisp().arg("figure").arg(&run).args(["--panel", panel, "--size", "640x400", "--out"]).arg(&out_path).output().expect("runs");
        assert!(out.status.success(), "{panel}: {}", String::from_utf8_lossy(&out.stderr));
        let bytes = std::fs::read(&out_path).expect("the figure");
        assert!(bytes.starts_with(magic), "{panel}");
    }
    // A committed benchmark folder: every method's mean and band.
    let results = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/results/protocol/maze-easy-cpu");
    let svg = dir.path().join("protocol.svg");
    let out = crisp().args(["figure", results, "--panel", "compare", "--dark", "--out"]).arg(&svg).output().expect("runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&svg).expect("svg");
    assert!(text.contains("crisp-irl (3 seeds)") && text.contains("bc (3 seeds)"), "the methods are in the legend");
    let run = run.display().to_string();
    assert_one_line_error(&["figure", &run, "--out", "f.jpeg"], 1, "jpeg");
    assert_one_line_error(&["figure", &run, "--size", "big", "--out", "f.svg"], 1, "--size big");
    assert_one_line_error(&["figure", &run, "--panel", "pie", "--out", "f.svg"], 1, "--panel pie");
    assert_one_line_error(&["figure", &run, "--size", "10x10", "--out", "f.svg"], 1, "10x10");
}
