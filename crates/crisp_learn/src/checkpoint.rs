//! Checkpoint archives: everything a learner needs to resume bit for bit.
//!
//! An [`Archive`] is a directory on disk:
//! - `weights.safetensors`: every network's weights (`[d_in, d_out]` matrices and biases, f32),
//!   named `<owner>.<network>.<layer>.weight|bias`, readable by any safetensors reader;
//! - `buffers.safetensors`: replay buffers, `D_g` and expert rows (f32 and u64 arrays);
//! - `optim/<name>.bpk`: each Adam optimizer's state, as burn's own burnpack record;
//! - `state.json`: scalars, RNG states, normalizers and the parameter ids that tie the
//!   optimizer records to the weights.
//!
//! [`Archive::write_dir`] writes into a sibling temporary directory and renames it into place, so
//! a crash never leaves a half-written checkpoint under the final name. Every read names the file
//! and the entry that is missing or malformed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A named array.
#[derive(Clone, Debug, PartialEq)]
pub enum Array {
    /// f32 values with a shape.
    F32 { shape: Vec<usize>, data: Vec<f32> },
    /// u64 values with a shape.
    U64 { shape: Vec<usize>, data: Vec<u64> },
}

/// Why a checkpoint could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A file is there but its content is not what a checkpoint holds.
    #[error("{path}: {problem}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
}

/// The in-memory form of a checkpoint directory.
#[derive(Clone, Debug, Default)]
pub struct Archive {
    /// Network weights (`weights.safetensors`).
    pub weights: BTreeMap<String, Array>,
    /// Buffers (`buffers.safetensors`).
    pub buffers: BTreeMap<String, Array>,
    /// Optimizer records (`optim/<name>.bpk`).
    pub blobs: BTreeMap<String, Vec<u8>>,
    /// Scalars and small state (`state.json`).
    pub state: serde_json::Map<String, serde_json::Value>,
    /// burn parameter ids per weight name (in `state.json`): optimizer records refer to
    /// parameters by id, so restored weights take their old ids.
    pub param_ids: BTreeMap<String, u64>,
    /// Where it was read from (for error messages); empty for a new archive.
    pub source: PathBuf,
    /// Read from one file ([`Archive::from_single_file`]): errors name that file alone.
    single_file: bool,
}

const WEIGHTS: &str = "weights.safetensors";
const BUFFERS: &str = "buffers.safetensors";
const STATE: &str = "state.json";
const OPTIM: &str = "optim";
const PARAM_IDS: &str = "param_ids";
/// The metadata key of a single-file archive's state.
const SINGLE_STATE: &str = "crisp.state";

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CheckpointError + '_ {
    move |source| CheckpointError::Io { path: path.to_path_buf(), source }
}

fn format_error(path: &Path, problem: impl Into<String>) -> CheckpointError {
    CheckpointError::Format { path: path.to_path_buf(), problem: problem.into() }
}

fn to_safetensors(arrays: &BTreeMap<String, Array>, path: &Path) -> Result<Vec<u8>, CheckpointError> {
    to_safetensors_with(arrays, path, None)
}

fn to_safetensors_with(arrays: &BTreeMap<String, Array>, path: &Path, metadata: Option<std::collections::HashMap<String, String>>) -> Result<Vec<u8>, CheckpointError> {
    let bytes: Vec<(String, safetensors::Dtype, Vec<usize>, Vec<u8>)> = arrays
        .iter()
        .map(|(name, a)| match a {
            Array::F32 { shape, data } => (name.clone(), safetensors::Dtype::F32, shape.clone(), data.iter().flat_map(|v| v.to_le_bytes()).collect()),
            Array::U64 { shape, data } => (name.clone(), safetensors::Dtype::U64, shape.clone(), data.iter().flat_map(|v| v.to_le_bytes()).collect()),
        })
        .collect();
    let mut views = Vec::with_capacity(bytes.len());
    for (name, dtype, shape, data) in &bytes {
        let view = safetensors::tensor::TensorView::new(*dtype, shape.clone(), data).map_err(|e| format_error(path, format!("{name}: {e}")))?;
        views.push((name.as_str(), view));
    }
    safetensors::serialize(views, metadata).map_err(|e| format_error(path, e.to_string()))
}

fn from_safetensors(bytes: &[u8], path: &Path) -> Result<BTreeMap<String, Array>, CheckpointError> {
    let st = safetensors::SafeTensors::deserialize(bytes).map_err(|e| format_error(path, format!("not a safetensors file: {e}")))?;
    let mut out = BTreeMap::new();
    for (name, view) in st.tensors() {
        let shape = view.shape().to_vec();
        let data = view.data();
        let array = match view.dtype() {
            safetensors::Dtype::F32 => Array::F32 { shape, data: data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect() },
            safetensors::Dtype::U64 => Array::U64 { shape, data: data.chunks_exact(8).map(|c| u64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]])).collect() },
            other => return Err(format_error(path, format!("{name}: unexpected dtype {other:?}"))),
        };
        out.insert(name, array);
    }
    Ok(out)
}

/// Writes and syncs one file, so the rename that publishes its directory comes after its bytes.
fn write_file(path: &Path, bytes: &[u8]) -> Result<(), CheckpointError> {
    use std::io::Write as _;
    let mut file = std::fs::File::create(path).map_err(io(path))?;
    file.write_all(bytes).map_err(io(path))?;
    file.sync_all().map_err(io(path))
}

/// Syncs a directory's entries (the names written or renamed in it). Windows cannot open a
/// directory as a file; there this is a no-op.
fn sync_dir(dir: &Path) -> Result<(), CheckpointError> {
    #[cfg(unix)]
    std::fs::File::open(dir).and_then(|d| d.sync_all()).map_err(io(dir))?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

impl Archive {
    /// Writes the archive as directory `dir`, atomically: everything goes into
    /// `.<name>.tmp` next to it, which is then renamed to `dir` (replacing an older one).
    ///
    /// Weights that are not all finite are refused (a diverged network is never saved), every
    /// file and directory is synced before the rename, and a write that fails removes its
    /// temporary directory.
    pub fn write_dir(&self, dir: &Path) -> Result<(), CheckpointError> {
        for (name, array) in &self.weights {
            if let Array::F32 { data, .. } = array
                && let Some(v) = data.iter().find(|v| !v.is_finite())
            {
                return Err(format_error(dir, format!("{name} holds a non-finite weight ({v}): the network diverged, so it is not saved")));
            }
        }
        let parent = dir.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent).map_err(io(parent))?;
        let name = dir.file_name().map_or_else(|| "checkpoint".into(), |n| n.to_string_lossy().into_owned());
        let tmp = parent.join(format!(".{name}.tmp"));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(io(&tmp))?;
        }
        if let Err(e) = self.write_contents(&tmp) {
            let _ = std::fs::remove_dir_all(&tmp);
            return Err(e);
        }
        if dir.exists() {
            let old = parent.join(format!(".{name}.old"));
            if old.exists() {
                std::fs::remove_dir_all(&old).map_err(io(&old))?;
            }
            std::fs::rename(dir, &old).map_err(io(dir))?;
            std::fs::rename(&tmp, dir).map_err(io(dir))?;
            std::fs::remove_dir_all(&old).map_err(io(&old))?;
        } else {
            std::fs::rename(&tmp, dir).map_err(io(dir))?;
        }
        sync_dir(parent)
    }

    /// Everything of [`Archive::write_dir`] into directory `tmp`, synced.
    fn write_contents(&self, tmp: &Path) -> Result<(), CheckpointError> {
        std::fs::create_dir_all(tmp.join(OPTIM)).map_err(io(tmp))?;
        let weights = tmp.join(WEIGHTS);
        write_file(&weights, &to_safetensors(&self.weights, &weights)?)?;
        let buffers = tmp.join(BUFFERS);
        write_file(&buffers, &to_safetensors(&self.buffers, &buffers)?)?;
        for (name, blob) in &self.blobs {
            write_file(&tmp.join(OPTIM).join(format!("{name}.bpk")), blob)?;
        }
        let state = tmp.join(STATE);
        let mut full = self.state.clone();
        full.insert(PARAM_IDS.into(), serde_json::to_value(&self.param_ids).unwrap_or_default());
        let json = serde_json::to_vec_pretty(&full).map_err(|e| format_error(&state, e.to_string()))?;
        write_file(&state, &json)?;
        sync_dir(&tmp.join(OPTIM))?;
        sync_dir(tmp)
    }

    /// The archive's weights and state as **one** safetensors file: the state JSON rides in the
    /// file's `__metadata__` under `crisp.state`. For small archives (a policy to share or to
    /// bundle with the web build); buffers and optimizer records are not included.
    pub fn to_single_file(&self) -> Result<Vec<u8>, CheckpointError> {
        let mut full = self.state.clone();
        full.insert(PARAM_IDS.into(), serde_json::to_value(&self.param_ids).unwrap_or_default());
        let path = Path::new("<single-file archive>");
        let json = serde_json::to_string(&full).map_err(|e| format_error(path, e.to_string()))?;
        let bytes = to_safetensors_with(&self.weights, path, Some(std::collections::HashMap::from([(SINGLE_STATE.to_owned(), json)])))?;
        Ok(bytes)
    }

    /// Reads what [`Archive::to_single_file`] wrote; `name` (a path or a label) is used in errors.
    pub fn from_single_file(name: &str, bytes: &[u8]) -> Result<Self, CheckpointError> {
        let path = PathBuf::from(name);
        let (_, meta) = safetensors::SafeTensors::read_metadata(bytes).map_err(|e| format_error(&path, format!("not a safetensors file: {e}")))?;
        let json =
            meta.metadata().as_ref().and_then(|m| m.get(SINGLE_STATE)).ok_or_else(|| format_error(&path, format!("no {SINGLE_STATE:?} metadata: not a CRISP policy file")))?;
        let mut state: serde_json::Map<String, serde_json::Value> = serde_json::from_str(json).map_err(|e| format_error(&path, format!("{SINGLE_STATE}: {e}")))?;
        let param_ids = match state.remove(PARAM_IDS) {
            Some(v) => serde_json::from_value(v).map_err(|e| format_error(&path, format!("entry \"param_ids\": {e}")))?,
            None => BTreeMap::new(),
        };
        let weights = from_safetensors(bytes, &path)?;
        Ok(Self { weights, buffers: BTreeMap::new(), blobs: BTreeMap::new(), state, param_ids, source: path, single_file: true })
    }

    /// Reads a directory written by [`Archive::write_dir`].
    pub fn read_dir(dir: &Path) -> Result<Self, CheckpointError> {
        Self::read_dir_parts(dir, true)
    }

    /// Reads only the weights and the state of a directory written by [`Archive::write_dir`]:
    /// no buffers and no optimizer records (a policy out of a whole-run checkpoint, without its
    /// replays).
    pub fn read_weights_and_state(dir: &Path) -> Result<Self, CheckpointError> {
        Self::read_dir_parts(dir, false)
    }

    fn read_dir_parts(dir: &Path, everything: bool) -> Result<Self, CheckpointError> {
        let state_path = dir.join(STATE);
        let read = |p: &Path| std::fs::read(p).map_err(io(p));
        let mut state: serde_json::Map<String, serde_json::Value> =
            serde_json::from_slice(&read(&state_path)?).map_err(|e| format_error(&state_path, format!("not a checkpoint state file: {e}")))?;
        let param_ids = match state.remove(PARAM_IDS) {
            Some(v) => serde_json::from_value(v).map_err(|e| format_error(&state_path, format!("entry \"param_ids\": {e}")))?,
            None => BTreeMap::new(),
        };
        let weights_path = dir.join(WEIGHTS);
        let weights = from_safetensors(&read(&weights_path)?, &weights_path)?;
        let mut blobs = BTreeMap::new();
        if !everything {
            return Ok(Self { weights, buffers: BTreeMap::new(), blobs, state, param_ids, source: dir.to_path_buf(), single_file: false });
        }
        let buffers_path = dir.join(BUFFERS);
        let buffers = from_safetensors(&read(&buffers_path)?, &buffers_path)?;
        let optim = dir.join(OPTIM);
        for entry in std::fs::read_dir(&optim).map_err(io(&optim))? {
            let path = entry.map_err(io(&optim))?.path();
            if let Some(name) = path.file_name().and_then(|n| n.to_str()).and_then(|n| n.strip_suffix(".bpk")) {
                blobs.insert(name.to_owned(), read(&path)?);
            }
        }
        Ok(Self { weights, buffers, blobs, state, param_ids, source: dir.to_path_buf(), single_file: false })
    }

    fn file(&self, name: &str) -> PathBuf {
        if self.single_file { self.source.clone() } else { self.source.join(name) }
    }

    /// Stores a serializable value in `state.json`.
    pub fn put_state<T: serde::Serialize>(&mut self, key: &str, value: &T) {
        let v = serde_json::to_value(value).unwrap_or(serde_json::Value::Null);
        self.state.insert(key.to_owned(), v);
    }

    /// Reads a value from `state.json`.
    pub fn state<T: serde::de::DeserializeOwned>(&self, key: &str) -> Result<T, CheckpointError> {
        let path = self.file(STATE);
        let v = self.state.get(key).ok_or_else(|| format_error(&path, format!("missing entry {key:?}")))?;
        serde_json::from_value(v.clone()).map_err(|e| format_error(&path, format!("entry {key:?}: {e}")))
    }

    /// An f32 array of `weights` (`weights == true`) or `buffers`, with its expected element
    /// count checked when given.
    pub fn f32s(&self, weights: bool, name: &str, expected_len: Option<usize>) -> Result<(Vec<usize>, &[f32]), CheckpointError> {
        let (map, file) = if weights { (&self.weights, WEIGHTS) } else { (&self.buffers, BUFFERS) };
        let path = self.file(file);
        match map.get(name) {
            Some(Array::F32 { shape, data }) => {
                if let Some(n) = expected_len
                    && n != data.len()
                {
                    return Err(format_error(&path, format!("{name}: {} values, expected {n}", data.len())));
                }
                Ok((shape.clone(), data))
            }
            Some(Array::U64 { .. }) => Err(format_error(&path, format!("{name}: u64, expected f32"))),
            None => Err(format_error(&path, format!("missing tensor {name:?}"))),
        }
    }

    /// A u64 array of `buffers`.
    pub fn u64s(&self, name: &str) -> Result<&[u64], CheckpointError> {
        let path = self.file(BUFFERS);
        match self.buffers.get(name) {
            Some(Array::U64 { data, .. }) => Ok(data),
            Some(Array::F32 { .. }) => Err(format_error(&path, format!("{name}: f32, expected u64"))),
            None => Err(format_error(&path, format!("missing tensor {name:?}"))),
        }
    }

    /// An optimizer record.
    pub fn blob(&self, name: &str) -> Result<&[u8], CheckpointError> {
        self.blobs.get(name).map(Vec::as_slice).ok_or_else(|| format_error(&self.file(OPTIM).join(format!("{name}.bpk")), "missing optimizer record"))
    }

    /// A format error about `state.json` (for loaders that check what they read).
    pub fn state_error(&self, problem: impl Into<String>) -> CheckpointError {
        format_error(&self.file(STATE), problem)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn archives_round_trip_through_a_directory() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut a = Archive::default();
        a.weights.insert("net.0.weight".into(), Array::F32 { shape: vec![2, 3], data: vec![1.0, -2.0, 3.5, 0.0, 1e-7, f32::MAX] });
        a.buffers.insert("replay.lens".into(), Array::U64 { shape: vec![2], data: vec![7, u64::MAX] });
        a.blobs.insert("actor".into(), vec![1, 2, 3]);
        a.put_state("epoch", &12usize);
        a.param_ids.insert("net.0.weight".into(), 42);
        let path = dir.path().join("ckpt");
        a.write_dir(&path).expect("write");
        // Written twice: the second replaces the first, nothing left beside it.
        a.write_dir(&path).expect("rewrite");
        let names: Vec<_> = std::fs::read_dir(dir.path()).expect("ls").map(|e| e.expect("entry").file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("ckpt")]);
        let b = Archive::read_dir(&path).expect("read");
        assert_eq!(b.weights, a.weights);
        assert_eq!(b.buffers, a.buffers);
        assert_eq!(b.blobs, a.blobs);
        assert_eq!(b.param_ids, a.param_ids);
        assert_eq!(b.state::<usize>("epoch").expect("epoch"), 12);
        let err = b.f32s(true, "net.1.weight", None).expect_err("missing").to_string();
        assert!(err.contains("weights.safetensors") && err.contains("net.1.weight"), "{err}");
        let err = b.f32s(true, "net.0.weight", Some(5)).expect_err("wrong length").to_string();
        assert!(err.contains("6 values, expected 5"), "{err}");
    }

    #[test]
    fn a_damaged_checkpoint_names_its_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut a = Archive::default();
        a.put_state("epoch", &1usize);
        let path = dir.path().join("ckpt");
        a.write_dir(&path).expect("write");
        std::fs::write(path.join("weights.safetensors"), b"garbage").expect("damage");
        let err = Archive::read_dir(&path).expect_err("garbage").to_string();
        assert!(err.contains("weights.safetensors") && err.contains("not a safetensors file"), "{err}");
        std::fs::remove_file(path.join("state.json")).expect("remove");
        let err = Archive::read_dir(&path).expect_err("missing").to_string();
        assert!(err.contains("state.json"), "{err}");
    }
}
