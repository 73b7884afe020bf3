use std::path::{Path, PathBuf};

use super::*;

const FILE: &str = r#"
name = "grid"
tasks = ["maze-easy", "pick-easy"]
methods = ["crisp-irl", "bc"]
seeds = [0, 1]
epochs = 30
epochs_for = { pick-easy = 50 }

[config]
budget = { eval_every = 5 }

[[variant]]
name = "cpu"

[[variant]]
name = "authors"
config = { preset = "authors", regularizer = { psi = 0.5 } }

[[eval]]
name = "train"
instances = "train"

[[eval]]
name = "far"
instances = "300..310"
episodes = 4
"#;

fn planned(text: &str) -> Result<Manifest, SweepError> {
    plan(&SweepFile::parse(text, "grid.sweep.toml")?, "grid.sweep.toml")
}

#[test]
fn a_sweep_plans_every_run_in_a_fixed_order_with_its_overlays_resolved() {
    let m = planned(FILE).expect("plans");
    assert_eq!(m.entries.len(), 2 * 2 * 2 * 2);
    let ids: Vec<&str> = m.entries.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(
        &ids[..5],
        ["maze-easy/cpu/crisp-irl-seed0", "maze-easy/cpu/crisp-irl-seed1", "maze-easy/cpu/bc-seed0", "maze-easy/cpu/bc-seed1", "maze-easy/authors/crisp-irl-seed0"]
    );
    assert_eq!(ids[15], "pick-easy/authors/bc-seed1");
    for (i, e) in m.entries.iter().enumerate() {
        assert_eq!(e.index, i);
        assert_eq!(e.folder, format!("runs/{}", e.id));
        let c = e.train_config().expect("resolved config reads back");
        assert_eq!(c.task.name.name(), e.task);
        assert_eq!(c.method.name(), e.method);
        assert_eq!(c.seed, e.seed);
        assert_eq!(c.budget.epochs, if e.task == "pick-easy" { 50 } else { 30 });
        assert_eq!(c.budget.epochs, e.epochs);
        // [config] reaches every run; the variant's overlay only its own.
        assert_eq!(c.budget.eval_every, 5);
        let authors = e.variant == "authors";
        assert_eq!(c.protocol.success_rule == crisp::config::SuccessRule::Final, authors, "{}", e.id);
        assert_eq!(c.regularizer.psi == 0.5, authors, "{}", e.id);
        // The task preset is under it all.
        let preset = TrainConfig::default().with_task(c.task.name);
        assert_eq!(c.pip, preset.pip);
        assert_eq!(e.evals, vec![Evaluation { name: "train".into(), instances: [0, 100], episodes: 100 }, Evaluation { name: "far".into(), instances: [300, 310], episodes: 4 }]);
    }
    // The same file gives the same manifest.
    assert_eq!(planned(FILE).expect("plans"), m);
}

#[test]
fn a_sweep_without_variants_or_evals_has_one_default_variant_and_train_and_test() {
    let m = planned("name = \"s\"\ntasks = [\"maze\"]\nmethods = [\"flat\"]\nseeds = [3]\n").expect("plans");
    assert_eq!(m.entries.len(), 1);
    let e = &m.entries[0];
    assert_eq!(e.id, "maze/default/flat-seed3");
    assert_eq!(e.evals.iter().map(|e| e.name.as_str()).collect::<Vec<_>>(), ["train", "test"]);
    assert_eq!(
        e.train_config().expect("config"),
        TrainConfig::default().with_task(TaskKind::Maze).with(|c| {
            c.method = Method::Flat;
            c.seed = 3;
        })
    );
    assert_eq!((m.checkpoint_every, m.keep_last), (DEFAULT_CHECKPOINT_EVERY, DEFAULT_KEEP_LAST));
}

#[test]
fn bad_sweep_files_are_refused_with_the_file_and_the_field() {
    let base = "name = \"s\"\ntasks = [\"maze\"]\nmethods = [\"flat\"]\nseeds = [0]\n";
    let bad = |text: String, needle: &str| {
        let e = planned(&text).expect_err("refused");
        assert!(e.0.contains("grid.sweep.toml") && e.0.contains(needle), "{e}");
    };
    bad(base.replace("maze", "mars"), "unknown task");
    bad(base.replace("flat", "flot"), "unknown method");
    bad(base.replace("[0]", "[0, 0]"), "seeds");
    bad(base.replace("[0]", "[]"), "at least one");
    bad(base.replace("\"s\"", "\"a b\""), "name");
    bad(format!("{base}epochs = 0\n"), "epochs");
    bad(format!("{base}epochs_for = {{ pick = 5 }}\n"), "epochs_for");
    bad(format!("{base}keep_last = 0\n"), "keep_last");
    bad(format!("{base}colour = 1\n"), "colour");
    bad(format!("{base}[config]\nmethod = \"bc\"\n"), "method");
    bad(format!("{base}[config]\ntask = {{ name = \"pick\" }}\n"), "task.name");
    bad(format!("{base}[config]\nbudget = {{ batch_sise = 3 }}\n"), "batch_sise");
    bad(format!("{base}[config]\nbudget = {{ batch_size = 0 }}\n"), "batch_size");
    bad(format!("{base}[[variant]]\nname = \"v\"\nconfig = {{ preset = \"fast\" }}\n"), "preset");
    bad(format!("{base}[[variant]]\nname = \"v\"\n[[variant]]\nname = \"v\"\n"), "twice");
    bad(format!("{base}[[eval]]\nname = \"e\"\ninstances = \"5..2\"\n"), "empty");
    bad(format!("{base}[[eval]]\nname = \"e\"\ninstances = \"test\"\nepisodes = 0\n"), "episodes");
    assert!(SweepFile::parse("name = ", "x.sweep.toml").expect_err("bad TOML").0.starts_with("x.sweep.toml: "));
}

#[test]
fn planning_again_is_idempotent_and_a_different_plan_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let m = planned(FILE).expect("plans");
    assert_eq!(write_plan(&m, FILE, dir.path()).expect("writes"), PlanOutcome::Written);
    let bytes = std::fs::read(dir.path().join(MANIFEST)).expect("written");
    assert_eq!(write_plan(&m, FILE, dir.path()).expect("same plan"), PlanOutcome::UpToDate);
    assert_eq!(std::fs::read(dir.path().join(MANIFEST)).expect("kept"), bytes);
    assert_eq!(std::fs::read_to_string(dir.path().join(SWEEP_COPY)).expect("copy"), FILE);
    assert_eq!(Manifest::load(dir.path()).expect("reads"), m);
    let other = planned(&FILE.replace("psi = 0.5", "psi = 0.25")).expect("plans");
    let e = write_plan(&other, FILE, dir.path()).expect_err("refused");
    assert!(e.0.contains("maze-easy/authors/crisp-irl-seed0") && e.0.contains("another config"), "{e}");
    assert_eq!(std::fs::read(dir.path().join(MANIFEST)).expect("kept"), bytes);
    assert!(Manifest::load(dir.path()).expect("reads").entry(99).expect_err("out of range").0.contains("16 runs"));
    // A manifest edited by hand to leave the folder is refused.
    let text = String::from_utf8(bytes).expect("utf-8").replace("\"runs/maze-easy/cpu/bc-seed0\"", "\"../elsewhere\"");
    std::fs::write(dir.path().join(MANIFEST), text).expect("writes");
    assert!(Manifest::load(dir.path()).expect_err("refused").0.contains("leaves the sweep folder"));
    assert!(Manifest::load(&dir.path().join("none")).expect_err("no manifest").0.contains("crisp sweep plan"));
}

#[test]
fn a_run_folder_reads_as_done_running_failed_or_missing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = dir.path();
    assert_eq!(state(run, "here"), RunState::Missing { resumable: false });
    markers::write(run, markers::FAILED, "NaN loss at epoch 3\nmore").expect("writes");
    assert_eq!(state(run, "here"), RunState::Failed("NaN loss at epoch 3".into()));
    // An attempt under way on this host, by a live process (this one), or on another host.
    markers::write(run, markers::RUNNING, &format!("here {}\n", std::process::id())).expect("writes");
    assert_eq!(state(run, "here"), RunState::Running { host: "here".into(), pid: std::process::id() });
    markers::write(run, markers::RUNNING, "node7 1\n").expect("writes");
    assert_eq!(state(run, "here").name(), "running");
    // Of this host, by a process that is gone: it failed.
    if cfg!(target_os = "linux") {
        markers::write(run, markers::RUNNING, &format!("here {}\n", u32::MAX - 1)).expect("writes");
        assert!(matches!(state(run, "here"), RunState::Failed(why) if why.contains("resumes")));
    }
    markers::write(run, markers::DONE, "").expect("writes");
    assert_eq!(state(run, "here"), RunState::Done);
    markers::remove(run, markers::DONE).expect("removes");
    markers::remove(run, markers::DONE).expect("removing a missing marker is fine");
}

fn report(name: &str, ever: f32, fin: f32) -> NamedEval {
    NamedEval {
        name: name.into(),
        report: EvalReport {
            checkpoint: "c".into(),
            task: "maze".into(),
            method: "flat".into(),
            seed: 0,
            epoch: 4,
            instances: [0, 100],
            split: "train".into(),
            episodes: 100,
            success_rule: crisp::config::SuccessRule::Ever,
            success: ever,
            success_ever: ever,
            success_final: fin,
            nonstationarity: None,
            redraw_goals: None,
            low_level: "learned".into(),
        },
    }
}

#[test]
fn collect_writes_the_summary_the_curves_over_seeds_and_the_results_tree_from_finished_runs_only() {
    let dir = tempfile::tempdir().expect("tempdir");
    let m = planned("name = \"s\"\ntasks = [\"maze\"]\nmethods = [\"flat\"]\nseeds = [0, 1, 2]\n").expect("plans");
    write_plan(&m, "", dir.path()).expect("writes");
    let header = crisp::trainer::EpochMetrics::CSV_HEADER;
    // epoch, env_steps, then test_success in column 5 (index 4).
    let row = |epoch: usize, steps: usize, test: &str| {
        let mut cells: Vec<String> = header.split(',').map(|_| String::new()).collect();
        cells[0] = epoch.to_string();
        cells[1] = steps.to_string();
        cells[4] = test.to_owned();
        cells.join(",")
    };
    for (seed, values) in [(0, ["0.2", "0.4"]), (1, ["0.0", "0.9"]), (2, ["0.3", "0.5"])] {
        let e = &m.entries[seed];
        let run = e.dir(dir.path());
        std::fs::create_dir_all(&run).expect("mkdir");
        let metrics = format!("{header}\n{}\n{}\n{}\n", row(0, 100, values[0]), row(1, 200, ""), row(2, 300 + 2 * seed, values[1]));
        std::fs::write(run.join("metrics.csv"), metrics).expect("writes");
        std::fs::write(run.join("config.toml"), &e.config).expect("writes");
        if seed == 2 {
            // Unfinished: in the summary, not in the curves or the tree.
            continue;
        }
        let result = RunResult {
            id: e.id.clone(),
            index: e.index,
            task: e.task.clone(),
            variant: e.variant.clone(),
            method: e.method.clone(),
            seed: e.seed,
            epochs: e.epochs,
            exit_status: 0,
            error: None,
            env_steps: Some(300),
            final_test_success: Some(0.4),
            evals: vec![report("train", 0.5, 0.25), report("test", 0.75, 0.5)],
            wall_seconds: 12.4,
            crisp_version: "0.1.0".into(),
            git_commit: "abc".into(),
            host: "here".into(),
            command_line: vec!["crisp".into()],
            ended_unix: 1,
        };
        result.save(&run).expect("saves");
        assert_eq!(RunResult::load(&run).expect("reads"), result);
        markers::write(&run, markers::DONE, "").expect("writes");
    }
    assert!(collect(dir.path(), "test_success", "here", true).expect_err("nowhere to publish").0.contains("publish"));
    let s = collect(dir.path(), "test_success", "here", false).expect("collects");
    assert_eq!(s, CollectSummary { runs: 3, done: 2, curve_rows: 2 });
    let summary = std::fs::read_to_string(dir.path().join("summary.csv")).expect("summary");
    let lines: Vec<&str> = summary.lines().collect();
    assert_eq!(lines[0], "id,task,variant,method,seed,state,epochs,env_steps,wall_seconds,final_test_success,train_ever,train_final,test_ever,test_final");
    assert_eq!(lines[1], format!("maze/default/flat-seed0,maze,default,flat,0,done,{},300,12,0.4,0.5,0.25,0.75,0.5", m.entries[0].epochs));
    assert!(lines[3].starts_with("maze/default/flat-seed2,maze,default,flat,2,missing,") && lines[3].ends_with(",,,,,,,"), "{}", lines[3]);
    let curves = std::fs::read_to_string(dir.path().join("curves.csv")).expect("curves");
    let lines: Vec<&str> = curves.lines().collect();
    assert_eq!(lines[0], "task,variant,method,column,epoch,env_steps,seeds,mean,min,max,iqm,iqm_low,iqm_high");
    // Epoch 0: seeds 0 and 1 at 0.2 and 0.0; epoch 2 at 0.4 and 0.9 (env steps 300 and 302).
    assert!(lines[1].starts_with("maze,default,flat,test_success,0,100,2,0.1000,0.0000,0.2000,0.1000,"), "{}", lines[1]);
    assert!(lines[2].starts_with("maze,default,flat,test_success,2,301,2,0.6500,0.4000,0.9000,0.6500,"), "{}", lines[2]);
    let tree = dir.path().join("results/maze-default/flat-seed0");
    for f in ["config.toml", "metrics.csv", "wall_seconds", "eval_train.json", "eval_test.json", "result.json"] {
        assert!(tree.join(f).is_file(), "{f}");
    }
    let test: EvalReport = serde_json::from_str(&std::fs::read_to_string(tree.join("eval_test.json")).expect("reads")).expect("parses");
    assert_eq!(test.success_final, 0.5);
    // A report of the earlier `crisp eval --json`, without `low_level`, still reads.
    let old = r#"{"checkpoint":"c","task":"maze","method":"bc","seed":0,"epoch":300,"instances":[0,100],"split":"train","episodes":100,"success_rule":"ever","success":1.0,"success_ever":1.0,"success_final":0.92,"nonstationarity":null,"redraw_goals":null}"#;
    assert_eq!(serde_json::from_str::<EvalReport>(old).expect("parses").low_level, "learned");
    assert!(!dir.path().join("results/maze-default/flat-seed2").exists());
    // A column metrics.csv lacks is named.
    assert!(collect(dir.path(), "test_sucess", "here", false).expect_err("refused").0.contains("test_sucess"));
}

/// Every committed sweep file plans, and every run it publishes that is committed under
/// `docs/results/` has the config the sweep plans for it: rerunning the sweep reruns those
/// runs. And every committed benchmark folder is some sweep's.
#[test]
fn the_committed_sweeps_plan_the_committed_runs_configs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(root.join("sweeps")).expect("sweeps/").map(|e| e.expect("entry").path()).filter(|p| p.to_string_lossy().ends_with(".sweep.toml")).collect();
    files.sort();
    assert!(files.len() >= 8, "{files:?}");
    let mut published = std::collections::BTreeSet::new();
    for f in &files {
        let text = std::fs::read_to_string(f).expect("reads");
        let source = f.display().to_string();
        let m = plan(&SweepFile::parse(&text, &source).expect("parses"), &source).expect("plans");
        let checks = check(&m, &root).expect("checks");
        let differing: Vec<String> = checks.iter().filter(|(_, c)| matches!(c, Check::Differs(_))).map(|(id, c)| format!("{id}: {c:?}")).collect();
        assert!(differing.is_empty(), "{source}: {differing:#?}");
        assert!(checks.iter().any(|(_, c)| *c == Check::Same), "{source}: no committed run");
        for e in &m.entries {
            if let Some(p) = e.published(m.publish.as_ref().expect("publishes")) {
                published.insert(p.parent().expect("a folder").to_path_buf());
            }
        }
    }
    // The benchmark folders: under docs/results, not the notebook's diagnostics, and not the
    // epoch profile (a measurement of time) or the one-off psi run of kitchen.md.
    let mut folders = Vec::new();
    let mut stack = vec![root.join("docs/results")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("dir") {
            let p = e.expect("entry").path();
            if p.is_dir() {
                if p.join("config.toml").is_file() {
                    folders.push(d.strip_prefix(&root).expect("inside").to_path_buf());
                    break;
                }
                stack.push(p);
            }
        }
    }
    folders.sort();
    folders.dedup();
    let skipped = ["docs/results/diagnostics", "docs/results/epoch_profile", "docs/results/kitchen_psi"];
    let uncovered: Vec<&PathBuf> = folders.iter().filter(|f| !skipped.iter().any(|s| f.starts_with(s)) && !published.contains(*f)).collect();
    assert!(uncovered.is_empty(), "benchmark folders no sweep publishes: {uncovered:?}");
}
