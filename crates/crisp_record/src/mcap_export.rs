//! MCAP export of runs and PIP traces, for papers and for tools that read MCAP (Foxglove,
//! the `mcap` CLI and Python package).
//!
//! Every channel carries JSON messages (`message_encoding = "json"`) with a JSON schema:
//! - `/crisp/config`: the run's resolved configuration (once, at time 0);
//! - `/crisp/metrics`: one [`crisp::trainer::EpochMetrics`] per epoch;
//! - `/crisp/curriculum`: each [`crisp::trainer::CurriculumSnapshot`];
//! - `/crisp/pip`: one [`crisp::pip::PipTrace`] per demo (every attempt with its path, and the
//!   segments), with the demo's layout and achieved-goal path.
//!
//! Log times are the epoch number in seconds (`epoch * 1e9` ns), so a run's timeline reads as
//! epochs in any MCAP viewer. Files are written to `<file>.tmp` and renamed when complete;
//! [`run_bytes`] and [`pip_bytes`] build the same file in memory (the web build's downloads).

use std::collections::BTreeMap;
#[cfg(not(target_arch = "wasm32"))]
use std::io::BufWriter;
use std::io::{Cursor, Seek, Write};
use std::path::Path;

use crisp::history::RunHistory;
use crisp::pip::Parsed;
use crisp_expert::Episode;

use crate::RecordError;

const NS_PER_EPOCH: u64 = 1_000_000_000;

fn err(path: &Path, problem: impl std::fmt::Display) -> RecordError {
    RecordError::Mcap { path: path.to_path_buf(), problem: problem.to_string() }
}

/// An MCAP file with JSON channels.
struct JsonMcap<W: Write + Seek> {
    writer: mcap::Writer<W>,
    channels: BTreeMap<&'static str, u16>,
    sequence: u32,
}

impl<W: Write + Seek> JsonMcap<W> {
    fn new(w: W) -> mcap::McapResult<Self> {
        Ok(Self { writer: mcap::Writer::new(w)?, channels: BTreeMap::new(), sequence: 0 })
    }

    fn channel(&mut self, topic: &'static str, title: &str) -> mcap::McapResult<u16> {
        if let Some(&id) = self.channels.get(topic) {
            return Ok(id);
        }
        let schema = serde_json::json!({ "title": title, "type": "object" }).to_string();
        let schema_id = self.writer.add_schema(title, "jsonschema", schema.as_bytes())?;
        let id = self.writer.add_channel(schema_id, topic, "json", &BTreeMap::new())?;
        self.channels.insert(topic, id);
        Ok(id)
    }

    fn write(&mut self, topic: &'static str, title: &str, epoch: usize, value: &impl serde::Serialize) -> mcap::McapResult<()> {
        let channel_id = self.channel(topic, title)?;
        let data = serde_json::to_vec(value).unwrap_or_default();
        self.sequence += 1;
        let t = epoch as u64 * NS_PER_EPOCH;
        self.writer.write_to_known_channel(&mcap::records::MessageHeader { channel_id, sequence: self.sequence, log_time: t, publish_time: t }, &data)
    }

    /// Writes the summary and returns the sink.
    fn finish(mut self) -> mcap::McapResult<W> {
        self.writer.finish()?;
        Ok(self.writer.into_inner())
    }
}

/// Writes `build`'s messages to `path` through a temporary file.
#[cfg(not(target_arch = "wasm32"))]
fn write_file(path: &Path, build: impl FnOnce(&mut JsonMcap<BufWriter<std::fs::File>>) -> mcap::McapResult<()>) -> Result<(), RecordError> {
    let name = path.file_name().map_or_else(|| "export.mcap".into(), |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    let file = std::fs::File::create(&tmp).map_err(|e| err(&tmp, e))?;
    let mut m = JsonMcap::new(BufWriter::new(file)).map_err(|e| err(path, e))?;
    build(&mut m).map_err(|e| err(path, e))?;
    let file = m.finish().map_err(|e| err(path, e))?.into_inner().map_err(|e| err(path, e.error()))?;
    drop(file);
    std::fs::rename(&tmp, path).map_err(|e| err(path, e))
}

/// `build`'s messages as the bytes of an MCAP file named `name` (for errors), in memory: what
/// the web build offers as a download.
fn write_bytes(name: &str, build: impl FnOnce(&mut JsonMcap<Cursor<Vec<u8>>>) -> mcap::McapResult<()>) -> Result<Vec<u8>, RecordError> {
    let path = Path::new(name);
    let mut m = JsonMcap::new(Cursor::new(Vec::new())).map_err(|e| err(path, e))?;
    build(&mut m).map_err(|e| err(path, e))?;
    Ok(m.finish().map_err(|e| err(path, e))?.into_inner())
}

/// A run's messages: its configuration, metrics and curriculum snapshots.
fn run_messages<W: Write + Seek>(m: &mut JsonMcap<W>, config: &impl serde::Serialize, history: &RunHistory) -> mcap::McapResult<()> {
    m.write("/crisp/config", "crisp.TrainConfig", 0, config)?;
    for metrics in &history.metrics {
        m.write("/crisp/metrics", "crisp.EpochMetrics", metrics.epoch, metrics)?;
    }
    for s in &history.snapshots {
        m.write("/crisp/curriculum", "crisp.CurriculumSnapshot", s.epoch, s)?;
    }
    Ok(())
}

/// PIP traces' messages, one per parsed demo.
fn pip_messages<W: Write + Seek>(m: &mut JsonMcap<W>, variant: &str, epoch: usize, demos: &[Episode], parsed: &[Parsed]) -> mcap::McapResult<()> {
    for p in parsed {
        let demo = demos.get(p.trace.demo);
        let msg = serde_json::json!({
            "variant": variant,
            "demo": p.trace.demo,
            "layout": demo.map(|d| d.layout),
            "demo_path": demo.map(|d| &d.achieved_goals),
            "trace": &p.trace,
        });
        m.write("/crisp/pip", "crisp.PipTrace", epoch, &msg)?;
    }
    Ok(())
}

/// A run: its configuration (any serializable value, usually the `TrainConfig`), metrics and
/// curriculum snapshots.
#[cfg(not(target_arch = "wasm32"))]
pub fn write_run(path: &Path, config: &impl serde::Serialize, history: &RunHistory) -> Result<(), RecordError> {
    write_file(path, |m| run_messages(m, config, history))
}

/// PIP traces of `parsed` over `demos` (at time `epoch`), with the variant's name.
#[cfg(not(target_arch = "wasm32"))]
pub fn write_pip(path: &Path, variant: &str, epoch: usize, demos: &[Episode], parsed: &[Parsed]) -> Result<(), RecordError> {
    write_file(path, |m| pip_messages(m, variant, epoch, demos, parsed))
}

/// [`write_run`]'s file as bytes in memory; `name` names it in errors.
pub fn run_bytes(name: &str, config: &impl serde::Serialize, history: &RunHistory) -> Result<Vec<u8>, RecordError> {
    write_bytes(name, |m| run_messages(m, config, history))
}

/// [`write_pip`]'s file as bytes in memory; `name` names it in errors.
pub fn pip_bytes(name: &str, variant: &str, epoch: usize, demos: &[Episode], parsed: &[Parsed]) -> Result<Vec<u8>, RecordError> {
    write_bytes(name, |m| pip_messages(m, variant, epoch, demos, parsed))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crisp::trainer::{CurriculumSnapshot, EpochMetrics};

    #[test]
    fn a_run_export_reads_back_with_the_mcap_reader() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("run.mcap");
        let history = RunHistory {
            metrics: (1..=5).map(|epoch| EpochMetrics { epoch, test_success: (epoch == 5).then_some(0.25), ..EpochMetrics::default() }).collect(),
            snapshots: vec![CurriculumSnapshot { epoch: 5, proposed: vec![], d_g: vec![(7, vec![0.1, 0.2, 0.4])] }],
        };
        write_run(&path, &serde_json::json!({"method": "crisp-irl"}), &history).expect("write");
        assert!(!dir.path().join(".run.mcap.tmp").exists());
        let bytes = std::fs::read(&path).expect("read");
        let mut topics = Vec::new();
        let mut last_metrics = None;
        for message in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
            let message = message.expect("a message");
            topics.push(message.channel.topic.clone());
            let v: serde_json::Value = serde_json::from_slice(&message.data).expect("JSON");
            if message.channel.topic == "/crisp/metrics" {
                assert_eq!(message.log_time, v["epoch"].as_u64().expect("epoch") * NS_PER_EPOCH);
                last_metrics = Some(v);
            }
        }
        assert_eq!(topics.iter().filter(|t| *t == "/crisp/metrics").count(), 5);
        assert_eq!(topics.iter().filter(|t| *t == "/crisp/config").count(), 1);
        assert_eq!(topics.iter().filter(|t| *t == "/crisp/curriculum").count(), 1);
        let last = last_metrics.expect("metrics");
        assert!((last["test_success"].as_f64().expect("success") - 0.25).abs() < 1e-6);
    }

    /// The same messages on the same channels, in the same order. Not byte for byte: the mcap
    /// writer lists the channels of its summary section in hash-map order, which differs
    /// between two writes of the same run.
    #[test]
    fn the_in_memory_file_holds_the_written_files_messages() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("run.mcap");
        let history = RunHistory { metrics: (1..=3).map(|epoch| EpochMetrics { epoch, ..EpochMetrics::default() }).collect(), snapshots: vec![] };
        let config = serde_json::json!({"method": "bc"});
        write_run(&path, &config, &history).expect("write");
        let bytes = run_bytes("run.mcap", &config, &history).expect("bytes");
        let written = std::fs::read(&path).expect("read");
        assert_eq!(written.len(), bytes.len());
        let messages = |b: &[u8]| -> Vec<(String, String, u64, u32, Vec<u8>)> {
            mcap::MessageStream::new(b)
                .expect("an MCAP file")
                .map(|m| {
                    let m = m.expect("a message");
                    (m.channel.topic.clone(), m.channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(), m.log_time, m.sequence, m.data.to_vec())
                })
                .collect()
        };
        assert_eq!(messages(&written), messages(&bytes));
        assert_eq!(messages(&bytes).len(), 4);
    }

    #[test]
    fn an_unwritable_path_is_an_error_naming_it() {
        let e = write_run(Path::new("/nonexistent-dir/run.mcap"), &0, &RunHistory::default()).expect_err("no dir");
        assert!(e.to_string().contains("nonexistent-dir"), "{e}");
    }
}
