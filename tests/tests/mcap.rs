//! The `PyPI` `mcap` package, an independent reader, accepts our MCAP exports: a run (the bundled
//! maze run's history) and a PIP parse. Every channel's schema is a JSON schema with properties,
//! the Foxglove scene channels carry Foxglove's well-known schema name, every message decodes as
//! JSON, and the run's config is a metadata record.
//!
//! Needs `mcap` in the venv `.ci/setup` makes (`bash scripts/test.sh` runs it), or `CRISP_PYTHON`.

use std::process::Command;

mod common;
use common::{INSTALL_HINT, python};

use crisp::config::TrainConfig;
use crisp::history::RunHistory;
use crisp_env::TaskKind;

/// Reads the file with the `mcap` package and prints one JSON line of what it found.
const READER: &str = r#"
import json, sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f)
    channels, bad = {}, []
    for schema, channel, message in reader.iter_messages():
        s = json.loads(schema.data)
        if schema.encoding != "jsonschema" or not s.get("properties"):
            bad.append(channel.topic)
        json.loads(message.data)
        channels.setdefault(channel.topic, [schema.name, 0])[1] += 1
    f.seek(0)
    metadata = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
print(json.dumps({"channels": channels, "bad": bad, "metadata": metadata}))
"#;

fn read(path: &std::path::Path) -> serde_json::Value {
    let python = python();
    let out = Command::new(&python).args(["-c", READER]).arg(path).output().unwrap_or_else(|e| panic!("cannot start {python} ({e}): {INSTALL_HINT}"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("No module named 'mcap'"), "the mcap package is not installed for {python}: {INSTALL_HINT}");
    assert!(out.status.success(), "{python} could not read {}:\n{err}", path.display());
    serde_json::from_slice(&out.stdout).expect("the reader's JSON line")
}

#[test]
fn pythons_mcap_reader_reads_a_run_export_with_real_schemas_and_scene_channels() {
    let text = include_str!("../../assets/runs/maze-crisp-irl-seed0.jsonl");
    let history = RunHistory::from_jsonl("maze-crisp-irl-seed0.jsonl", text).expect("the bundled history");
    let config = TrainConfig::default().with_task(TaskKind::MazeEasy);
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("run.mcap");
    crisp_record::mcap_export::write_run(&path, &config, &history).expect("export");
    let found = read(&path);
    assert_eq!(found["bad"], serde_json::json!([]), "channels whose schema has no properties");
    let channels = &found["channels"];
    assert_eq!(channels["/crisp/metrics"], serde_json::json!(["crisp.EpochMetrics", history.metrics.len()]));
    assert_eq!(channels["/crisp/config"][0], "crisp.TrainConfig");
    assert_eq!(channels["/crisp/curriculum"][1], history.snapshots.len());
    assert_eq!(channels["/scene"][0], "foxglove.SceneUpdate");
    assert_eq!(channels["/curriculum/scene"], serde_json::json!(["foxglove.SceneUpdate", history.snapshots.len()]));
    assert_eq!(found["metadata"]["crisp.config"]["task"], "maze-easy");
    assert_eq!(found["metadata"]["crisp.config"]["method"], config.method.name());
}

#[test]
fn pythons_mcap_reader_reads_a_pip_export() {
    let task = TaskKind::Pick;
    let (name, bytes) = crisp::bundled_demos(task);
    let demos = crisp_expert::DemoSet::from_npz_bytes(name, bytes, Some(task.make().spec())).expect("demos");
    let crisp::oracle::HandMade { primitive, pip, .. } = crisp::oracle::HandMade::for_task(task);
    let make = move || task.make();
    let parsed = crisp::pip::parse_all(&demos.episodes[..3], &make, primitive.as_ref(), &pip).expect("parse");
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("pip.mcap");
    crisp_record::mcap_export::write_pip(&path, task, "paper", &demos.episodes, &parsed).expect("export");
    let found = read(&path);
    assert_eq!(found["bad"], serde_json::json!([]));
    assert_eq!(found["channels"]["/crisp/pip"], serde_json::json!(["crisp.PipTrace", 3]));
    assert_eq!(found["channels"]["/pip/scene"], serde_json::json!(["foxglove.SceneUpdate", 3]));
    assert_eq!(found["channels"]["/scene"], serde_json::json!(["foxglove.SceneUpdate", 3]));
}
