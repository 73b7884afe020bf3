//! MCAP export of runs and PIP traces, for papers and for tools that read MCAP (Foxglove,
//! the `mcap` CLI and Python package).
//!
//! Every channel carries JSON messages (`message_encoding = "json"`) with a JSON schema derived
//! from its Rust type (schemars), named after it:
//! - `/crisp/config` (`crisp.TrainConfig`): the run's resolved configuration, once at time 0;
//!   the same config is also the file's `crisp.config` metadata record (its TOML, task, method
//!   and seed);
//! - `/crisp/metrics` (`crisp.EpochMetrics`): one per epoch;
//! - `/crisp/curriculum` (`crisp.CurriculumSnapshot`): each snapshot;
//! - `/crisp/pip` (`crisp.PipTrace`): one per demo (every attempt with its path, and the
//!   segments), with the demo's layout and achieved-goal path;
//! - `foxglove.SceneUpdate` channels ([`crate::foxglove`]), which Foxglove's 3-D panel draws:
//!   `/scene` (the task's bodies and goal), `/curriculum/scene` (each snapshot's proposed and
//!   reached subgoals, and `D_g`), `/pip/scene` (a demo's path, its attempts, its subgoals).
//!
//! A run's log times are the epoch number in seconds (`epoch * 1e9` ns), so its timeline reads
//! as epochs in any MCAP viewer. A PIP export's timeline is the demo index instead: at second
//! `i`, demo `i`'s trace and its instance's scene. Files are written to `<file>.tmp` and
//! renamed when complete; [`run_bytes`] and [`pip_bytes`] build the same file in memory (the
//! web build's downloads).

use std::collections::BTreeMap;
#[cfg(not(target_arch = "wasm32"))]
use std::io::BufWriter;
use std::io::{Cursor, Seek, Write};
use std::path::Path;

use crisp::config::TrainConfig;
use crisp::history::RunHistory;
use crisp::pip::{Parsed, PipTrace};
use crisp_env::TaskKind;
use crisp_expert::Episode;
use schemars::JsonSchema;

use crate::RecordError;
use crate::foxglove::{self, SceneUpdate};

const NS_PER_EPOCH: u64 = 1_000_000_000;

fn err(path: &Path, problem: impl std::fmt::Display) -> RecordError {
    RecordError::Mcap { path: path.to_path_buf(), problem: problem.to_string() }
}

/// The JSON schema of `T`, as the data of an MCAP `jsonschema` schema.
pub fn schema_of<T: JsonSchema>() -> String {
    schemars::schema_for!(T).as_value().to_string()
}

/// A PIP trace message: the trace and where it came from.
#[derive(serde::Serialize, JsonSchema)]
pub struct PipMessage<'a> {
    /// The parser (`paper`, `authors`, `window:K`).
    pub variant: &'a str,
    /// The demo's index in its set.
    pub demo: usize,
    /// The demo's task instance.
    pub layout: Option<u64>,
    /// The demo's achieved goals, step by step.
    pub demo_path: Option<&'a [Vec<f32>]>,
    /// What PIP did.
    pub trace: &'a PipTrace,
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

    /// The channel of `topic`, made on first use with `T`'s schema under `name`.
    fn channel<T: JsonSchema>(&mut self, topic: &'static str, name: &str) -> mcap::McapResult<u16> {
        if let Some(&id) = self.channels.get(topic) {
            return Ok(id);
        }
        let schema_id = self.writer.add_schema(name, "jsonschema", schema_of::<T>().as_bytes())?;
        let id = self.writer.add_channel(schema_id, topic, "json", &BTreeMap::new())?;
        self.channels.insert(topic, id);
        Ok(id)
    }

    /// One message at `second` seconds.
    fn write<T: serde::Serialize + JsonSchema>(&mut self, topic: &'static str, name: &str, second: usize, value: &T) -> mcap::McapResult<()> {
        let channel_id = self.channel::<T>(topic, name)?;
        let data = serde_json::to_vec(value).map_err(|e| mcap::McapError::Io(std::io::Error::other(e)))?;
        let t = second as u64 * NS_PER_EPOCH;
        self.sequence += 1;
        self.writer.write_to_known_channel(&mcap::records::MessageHeader { channel_id, sequence: self.sequence, log_time: t, publish_time: t }, &data)
    }

    /// A metadata record.
    fn metadata(&mut self, name: &str, entries: BTreeMap<String, String>) -> mcap::McapResult<()> {
        self.writer.write_metadata(&mcap::records::Metadata { name: name.to_owned(), metadata: entries })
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

/// A run's messages: its configuration (also as a metadata record), metrics, curriculum
/// snapshots, and the scene and curricula for Foxglove.
fn run_messages<W: Write + Seek>(m: &mut JsonMcap<W>, config: &TrainConfig, history: &RunHistory) -> mcap::McapResult<()> {
    let task = config.task.name;
    let toml = config.to_toml().map_err(|e| mcap::McapError::Io(std::io::Error::other(e.to_string())))?;
    let entries = [("toml", toml), ("task", task.name().to_owned()), ("method", config.method.name().to_owned()), ("seed", config.seed.to_string())];
    m.metadata("crisp.config", entries.into_iter().map(|(k, v)| (k.to_owned(), v)).collect())?;
    m.write("/crisp/config", "crisp.TrainConfig", 0, config)?;
    m.write("/scene", "foxglove.SceneUpdate", 0, &foxglove::scene_update(&task.make().scene(), 0))?;
    for metrics in &history.metrics {
        m.write("/crisp/metrics", "crisp.EpochMetrics", metrics.epoch, metrics)?;
    }
    for s in &history.snapshots {
        m.write("/crisp/curriculum", "crisp.CurriculumSnapshot", s.epoch, s)?;
        m.write("/curriculum/scene", "foxglove.SceneUpdate", s.epoch, &SceneUpdate { deletions: vec![], entities: vec![foxglove::curriculum_entity(task, s)] })?;
    }
    Ok(())
}

/// PIP traces' messages, one per parsed demo at the demo's index in seconds, with that demo's
/// scene (its instance: the maze's layout) for Foxglove.
fn pip_messages<W: Write + Seek>(m: &mut JsonMcap<W>, task: TaskKind, variant: &str, demos: &[Episode], parsed: &[Parsed]) -> mcap::McapResult<()> {
    let mut env = task.make();
    for p in parsed {
        let i = p.trace.demo;
        let demo = demos.get(i);
        let msg = PipMessage { variant, demo: i, layout: demo.map(|d| d.layout), demo_path: demo.map(|d| d.achieved_goals.as_slice()), trace: &p.trace };
        m.write("/crisp/pip", "crisp.PipTrace", i, &msg)?;
        if let Some(d) = demo {
            env.reset(d.layout);
            m.write("/scene", "foxglove.SceneUpdate", i, &foxglove::scene_update(&env.scene(), i))?;
            let entity = foxglove::pip_entity(task, i, i, &d.achieved_goals, p);
            m.write("/pip/scene", "foxglove.SceneUpdate", i, &SceneUpdate { deletions: vec![], entities: vec![entity] })?;
        }
    }
    Ok(())
}

/// A run: its resolved configuration, metrics and curriculum snapshots.
#[cfg(not(target_arch = "wasm32"))]
pub fn write_run(path: &Path, config: &TrainConfig, history: &RunHistory) -> Result<(), RecordError> {
    write_file(path, |m| run_messages(m, config, history))
}

/// PIP traces of `task`'s demos (`parsed[k].trace.demo` indexes `demos`).
#[cfg(not(target_arch = "wasm32"))]
pub fn write_pip(path: &Path, task: TaskKind, variant: &str, demos: &[Episode], parsed: &[Parsed]) -> Result<(), RecordError> {
    write_file(path, |m| pip_messages(m, task, variant, demos, parsed))
}

/// [`write_run`]'s file, in memory.
pub fn run_bytes(name: &str, config: &TrainConfig, history: &RunHistory) -> Result<Vec<u8>, RecordError> {
    write_bytes(name, |m| run_messages(m, config, history))
}

/// [`write_pip`]'s file, in memory.
pub fn pip_bytes(name: &str, task: TaskKind, variant: &str, demos: &[Episode], parsed: &[Parsed]) -> Result<Vec<u8>, RecordError> {
    write_bytes(name, |m| pip_messages(m, task, variant, demos, parsed))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crisp::trainer::{CurriculumSnapshot, EpochMetrics};

    fn config() -> TrainConfig {
        TrainConfig::default().with_task(TaskKind::Maze)
    }

    #[test]
    fn a_run_export_reads_back_with_the_mcap_reader() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("run.mcap");
        let history = RunHistory {
            metrics: (1..=5).map(|epoch| EpochMetrics { epoch, test_success: (epoch == 5).then_some(0.25), ..EpochMetrics::default() }).collect(),
            snapshots: vec![CurriculumSnapshot { epoch: 5, proposed: vec![(0, vec![vec![0.1, 0.2, 0.4]], vec![vec![0.1, 0.25, 0.4]])], d_g: vec![(7, vec![0.1, 0.2, 0.4])] }],
        };
        write_run(&path, &config(), &history).expect("write");
        assert!(!dir.path().join(".run.mcap.tmp").exists());
        let bytes = std::fs::read(&path).expect("read");
        let mut topics = Vec::new();
        let mut last_metrics = None;
        for message in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
            let message = message.expect("a message");
            topics.push(message.channel.topic.clone());
            let v: serde_json::Value = serde_json::from_slice(&message.data).expect("JSON");
            let schema = message.channel.schema.as_ref().expect("a schema");
            let schema: serde_json::Value = serde_json::from_slice(&schema.data).expect("a JSON schema");
            assert!(schema["properties"].as_object().is_some_and(|p| !p.is_empty()), "{}: a schema without properties", message.channel.topic);
            if message.channel.topic == "/crisp/metrics" {
                assert_eq!(message.log_time, v["epoch"].as_u64().expect("epoch") * NS_PER_EPOCH);
                last_metrics = Some(v);
            }
        }
        let count = |t: &str| topics.iter().filter(|x| *x == t).count();
        assert_eq!(count("/crisp/metrics"), 5);
        assert_eq!(count("/crisp/config"), 1);
        assert_eq!(count("/crisp/curriculum"), 1);
        assert_eq!(count("/scene"), 1);
        assert_eq!(count("/curriculum/scene"), 1);
        let last = last_metrics.expect("metrics");
        assert!((last["test_success"].as_f64().expect("success") - 0.25).abs() < 1e-6);
        // The config rides in a metadata record too.
        let summary = mcap::Summary::read(&bytes).expect("summary").expect("a summary");
        let index = summary.metadata_indexes.iter().find(|m| m.name == "crisp.config").expect("the config's metadata");
        let metadata = mcap::read::metadata(&bytes, index).expect("metadata");
        assert_eq!(metadata.metadata["task"], "maze");
        assert_eq!(TrainConfig::from_toml(&metadata.metadata["toml"], &TrainConfig::default()).expect("TOML that reads back"), config());
    }

    /// The same messages on the same channels, in the same order. Not byte for byte: the mcap
    /// writer lists the channels of its summary section in hash-map order, which differs
    /// between two writes of the same run.
    #[test]
    fn the_in_memory_file_holds_the_written_files_messages() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("run.mcap");
        let history = RunHistory { metrics: (1..=3).map(|epoch| EpochMetrics { epoch, ..EpochMetrics::default() }).collect(), snapshots: vec![] };
        write_run(&path, &config(), &history).expect("write");
        let bytes = run_bytes("run.mcap", &config(), &history).expect("bytes");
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
        assert_eq!(messages(&bytes).len(), 5);
    }

    #[test]
    fn a_pip_export_draws_each_demo_in_its_own_scene() {
        let (name, bytes) = crisp::bundled_demos(TaskKind::Maze);
        let demos = crisp_expert::demo::DemoSet::from_npz_bytes(name, bytes, None).expect("bundled demos");
        let crisp::oracle::HandMade { primitive, pip, .. } = crisp::oracle::HandMade::for_task(TaskKind::Maze);
        let mut env = TaskKind::Maze.make();
        let parsed: Vec<Parsed> = (0..2).map(|i| crisp::pip::parse(env.as_mut(), primitive.as_ref(), &demos.episodes[i], i, &pip).expect("parse")).collect();
        let bytes = pip_bytes("pip.mcap", TaskKind::Maze, "paper", &demos.episodes, &parsed).expect("bytes");
        let mut scenes = Vec::new();
        for message in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
            let message = message.expect("a message");
            let schema = message.channel.schema.as_ref().expect("a schema").name.clone();
            let v: serde_json::Value = serde_json::from_slice(&message.data).expect("JSON");
            if message.channel.topic == "/pip/scene" {
                assert_eq!(schema, "foxglove.SceneUpdate");
                let entity = &v["entities"][0];
                let demo = (message.log_time / NS_PER_EPOCH) as usize;
                // The demo's path, then one line per attempt.
                assert_eq!(entity["lines"].as_array().expect("lines").len(), 1 + parsed[demo].trace.attempts.len());
                assert_eq!(entity["spheres"].as_array().expect("spheres").len(), parsed[demo].transitions.len());
            }
            if message.channel.topic == "/scene" {
                scenes.push(v["entities"].as_array().expect("entities").len());
            }
        }
        assert_eq!(scenes.len(), 2, "one scene per demo");
    }

    #[test]
    fn rope_subgoals_are_drawn_as_chains_of_links() {
        let task = TaskKind::Rope;
        let (name, bytes) = crisp::bundled_demos(task);
        let demos = crisp_expert::demo::DemoSet::from_npz_bytes(name, bytes, None).expect("bundled demos");
        let crisp::oracle::HandMade { primitive, pip, .. } = crisp::oracle::HandMade::for_task(task);
        let mut env = task.make();
        let parsed = crisp::pip::parse(env.as_mut(), primitive.as_ref(), &demos.episodes[0], 0, &pip).expect("parse");
        let entity = foxglove::pip_entity(task, 0, 0, &demos.episodes[0].achieved_goals, &parsed);
        let chains: Vec<_> = entity.lines.iter().skip(1 + parsed.trace.attempts.len()).collect();
        assert_eq!(chains.len(), parsed.transitions.len(), "one chain per subgoal");
        let links = crisp_env::rope::RopeConfig::anchored().links;
        assert!(chains.iter().all(|c| c.points.len() == links), "{links} links each");
    }

    #[test]
    fn an_unwritable_path_is_an_error_naming_it() {
        let e = write_run(Path::new("/nonexistent-dir/run.mcap"), &config(), &RunHistory::default()).expect_err("no dir");
        assert!(e.to_string().contains("nonexistent-dir"), "{e}");
    }
}
