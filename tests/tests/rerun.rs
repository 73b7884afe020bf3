//! rerun's own reader accepts our recordings: a short training and a PIP parse, written
//! headless, pass `rerun rrd verify`, and hold the entities we log.
//!
//! Needs the `rerun` command of the `rerun-sdk` `PyPI` package at the crate's version (0.36.3):
//! the venv `.ci/setup` makes (`bash scripts/test.sh` runs it), or `CRISP_RERUN`.

use std::process::Command;

mod common;
use common::{INSTALL_HINT, python, venv_rerun};

use crisp::config::{Method, TrainConfig};
use crisp::trainer::Trainer;
use crisp_learn::sac::SacConfig;

fn rerun(args: &[&str], file: &std::path::Path) -> String {
    // `CRISP_RERUN`, else the venv's `rerun`, else `rerun` on PATH, else `python -m rerun`.
    let attempt = |program: &str, prefix: &[&str]| Command::new(program).args(prefix).args(args).arg(file).env("RERUN_ANALYTICS", "0").output();
    let (label, out) = match std::env::var("CRISP_RERUN").ok().or_else(venv_rerun) {
        Some(bin) => (bin.clone(), attempt(&bin, &[])),
        None => match attempt("rerun", &[]) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let python = python();
                (format!("{python} -m rerun"), attempt(&python, &["-m", "rerun"]))
            }
            other => ("rerun".into(), other),
        },
    };
    let out = out.unwrap_or_else(|e| panic!("cannot start `{label}` ({e}): {INSTALL_HINT} (or CRISP_RERUN)"));
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(!text.contains("No module named rerun"), "rerun-sdk is not installed for `{label}`: {INSTALL_HINT}");
    assert!(out.status.success(), "`{label} {}` failed on {}:\n{text}", args.join(" "), file.display());
    text
}

#[test]
fn a_training_recording_and_a_pip_recording_pass_reruns_reader() {
    let net = SacConfig { hidden: vec![16], ..SacConfig::default() };
    let config = TrainConfig::default().with(|w| {
        w.method = Method::CrispIrl;
        w.budget.epochs = 3;
        w.budget.updates_per_epoch = 1;
        w.budget.batch_size = 16;
        w.budget.expert_batch = 8;
        w.budget.expert_rl_rows = 4;
        w.high = net.clone();
        w.low = net;
        w.regularizer.discriminator = crisp_learn::discriminator::DiscriminatorConfig { hidden: vec![16], ..Default::default() };
        w.pip.period = 2;
        w.budget.eval_every = 1;
        w.budget.eval_episodes = 2;
        w.task.demo_count = Some(4);
    });
    let mut trainer = Trainer::new(config).expect("valid");
    let dir = tempfile::tempdir().expect("tempdir");
    let run_path = dir.path().join("run.rrd");
    let mut recorder = crisp_record::RunRecorder::create(&run_path, "test run", trainer.config().task.name, trainer.demos().to_vec()).expect("recording");
    let mut history = crisp::history::RunHistory::default();
    while !trainer.finished() {
        let report = trainer.step_epoch().expect("epoch");
        history.push(&report);
        recorder.log_epoch(&report).expect("log");
    }
    recorder.finish().expect("finish");
    assert!(!dir.path().join("run.rrd.tmp").exists(), "the temporary file is renamed away");
    assert!(rerun(&["rrd", "verify"], &run_path).contains("verified without error"));
    let stats = rerun(&["rrd", "stats"], &run_path);
    for entity in [
        "/metrics/test_success",
        "/metrics/low/critic",
        "/curriculum/proposed",
        "/curriculum/d_g",
        "/curriculum/links",
        "/pip/demo_0/attempts",
        "/pip/demo_0/attempt",
        "/pip/demo_0/scene/boxes",
        "/pip/demo_3/subgoals",
        "/scene/boxes",
        "/scene/goal",
    ] {
        assert!(stats.contains(entity), "{entity} missing from the recording:\n{stats}");
    }
    // The blueprint rides in the file as its own store, and the attempts have their timeline.
    for needle in ["/viewport", "blueprint", "pip_attempt"] {
        assert!(stats.contains(needle), "no {needle} in the recording:\n{stats}");
    }

    let demos = trainer.demos().to_vec();
    let parsed = trainer.parse(&demos, &trainer.config().pip.parser(crisp::method::Parsing::Pip)).expect("parse");
    let pip_path = dir.path().join("pip.rrd");
    crisp_record::record_pip(&pip_path, trainer.config().task.name, &demos, &parsed, "paper").expect("pip recording");
    assert!(rerun(&["rrd", "verify"], &pip_path).contains("verified without error"));

    // The workbench's run export: the history it holds, plus the last PIP traces.
    let export_path = dir.path().join("export.rrd");
    crisp_record::record_history(&export_path, "exported run", trainer.config().task.name, &history, &demos, Some(&parsed)).expect("history recording");
    assert!(rerun(&["rrd", "verify"], &export_path).contains("verified without error"));
    let stats = rerun(&["rrd", "stats"], &export_path);
    for entity in ["/metrics/test_success", "/curriculum/proposed", "/pip/demo_0/attempts"] {
        assert!(stats.contains(entity), "{entity} missing from the exported recording:\n{stats}");
    }
}
