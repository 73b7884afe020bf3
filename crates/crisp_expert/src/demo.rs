//! Expert demonstrations in memory ([`DemoSet`]) and on disk (`.npz`, format version 1).
//!
//! # The file format
//!
//! A demo file is a `NumPy` `.npz` archive (a zip of `.npy` arrays, deflate-compressed), so
//! `numpy.load("maze.npz")` reads it. With `N` episodes, `T` the longest episode's number of
//! actions, and `O`, `G`, `A` the task's observation, goal and action dimensions:
//!
//! | array | dtype | shape | meaning |
//! |---|---|---|---|
//! | `format_version` | int64 | `()` | `1` |
//! | `task` | `<U` | `()` | task name (`"maze"`) |
//! | `generator` | `<U` | `()` | what made the demos (`"rrt"`) |
//! | `generator_seed` | uint64 | `()` | the `--seed` they were made with |
//! | `layout` | int64 | `(N,)` | task instance of each episode (the maze's layout index) |
//! | `lengths` | int64 | `(N,)` | number of actions of each episode, `1..=T` |
//! | `observations` | float32 | `(N, T+1, O)` | states `s_0 .. s_len` |
//! | `achieved_goals` | float32 | `(N, T+1, G)` | achieved goal of each state |
//! | `desired_goals` | float32 | `(N, T+1, G)` | desired goal of each state |
//! | `actions` | float32 | `(N, T, A)` | action `a_t` taken in `s_t` |
//!
//! Episode `i` is `observations[i, :lengths[i] + 1]` and `actions[i, :lengths[i]]`; the rest
//! is zero padding. Loading checks every array's presence, dtype and shape, the task and its
//! dimensions, the lengths, and that no used value is NaN or infinite. Every failure is a
//! [`DemoError`] that names the file.
//!
//! Files are written deterministically (fixed zip timestamps, fixed array order), so the same
//! demos give the same bytes, and atomically (a temporary file renamed into place).

use std::fmt;
use std::io::{Cursor, Read, Write};
use std::path::{Path, PathBuf};

use crisp_env::EnvSpec;
use npyz::WriterBuilder;
use zip::write::SimpleFileOptions;

/// The version this code writes and reads.
pub const FORMAT_VERSION: i64 = 1;

/// One demonstration: states, goals and the actions between them.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// Task instance (the maze's layout index).
    pub layout: u64,
    /// `len + 1` observation vectors.
    pub observations: Vec<Vec<f32>>,
    /// `len + 1` achieved goals.
    pub achieved_goals: Vec<Vec<f32>>,
    /// `len + 1` desired goals.
    pub desired_goals: Vec<Vec<f32>>,
    /// `len` actions.
    pub actions: Vec<Vec<f32>>,
}

impl Episode {
    /// An episode on instance `layout` that so far holds only its first observation.
    pub fn starting_at(layout: u64, first: &crisp_env::Observation) -> Self {
        let mut e = Self { layout, observations: Vec::new(), achieved_goals: Vec::new(), desired_goals: Vec::new(), actions: Vec::new() };
        e.push_observation(first);
        e
    }

    /// Appends `action` and the observation it led to.
    pub fn record(&mut self, action: Vec<f32>, obs: &crisp_env::Observation) {
        self.actions.push(action);
        self.push_observation(obs);
    }

    fn push_observation(&mut self, o: &crisp_env::Observation) {
        self.observations.push(o.observation.clone());
        self.achieved_goals.push(o.achieved_goal.clone());
        self.desired_goals.push(o.desired_goal.clone());
    }

    /// The number of actions.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Whether the episode has no action.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// The active length: the number of steps up to and including the last one that moves
    /// something by more than `threshold` metres (2 mm in docs/results/fidelity.md), where a
    /// step's motion is the larger of the achieved goal's change and the change of the first
    /// three observation values (the gripper's position on the gripper tasks). A demo that
    /// holds still after reaching the goal is shorter than its [`Episode::len`].
    pub fn active_length(&self, threshold: f32) -> usize {
        let change = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt();
        (1..self.observations.len())
            .rev()
            .find(|&t| {
                let gripper = change(&self.observations[t][..3.min(self.observations[t].len())], &self.observations[t - 1]);
                gripper.max(change(&self.achieved_goals[t], &self.achieved_goals[t - 1])) > threshold
            })
            .unwrap_or(0)
    }
}

/// How long the demos of a set are: [`Episode::len`] and [`Episode::active_length`] at 2 mm,
/// and the active length in windows of the task's `c` (`low_level_horizon`).
#[derive(Clone, Debug, PartialEq)]
pub struct LengthReport {
    /// Steps recorded per demo, sorted.
    pub steps: Vec<usize>,
    /// Active lengths at 2 mm, sorted.
    pub active: Vec<usize>,
    /// The task's horizon `T`.
    pub horizon: usize,
    /// The task's `c`.
    pub window: usize,
}

/// The motion threshold of [`LengthReport`] (2 mm).
pub const MOTION_THRESHOLD: f32 = 0.002;

impl LengthReport {
    /// The report of `demos` for a task of horizon `horizon` and `c` = `window`.
    pub fn of(demos: &DemoSet, horizon: usize, window: usize) -> Self {
        let mut steps: Vec<usize> = demos.episodes.iter().map(Episode::len).collect();
        let mut active: Vec<usize> = demos.episodes.iter().map(|e| e.active_length(MOTION_THRESHOLD)).collect();
        steps.sort_unstable();
        active.sort_unstable();
        Self { steps, active, horizon, window: window.max(1) }
    }

    /// The value at fraction `q` (0 = min, 0.5 = median, 1 = max) of sorted `values`.
    pub fn quantile(values: &[usize], q: f64) -> usize {
        if values.is_empty() {
            return 0;
        }
        values[((values.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize]
    }

    /// The median active length as a fraction of the horizon.
    pub fn median_fill(&self) -> f64 {
        Self::quantile(&self.active, 0.5) as f64 / self.horizon.max(1) as f64
    }

    /// The fewest windows of `c` any demo's active length spans.
    pub fn min_windows(&self) -> f64 {
        Self::quantile(&self.active, 0.0) as f64 / self.window as f64
    }

    /// One line per measure, as `crisp inspect` prints them.
    pub fn lines(&self) -> Vec<String> {
        let q = |v: &[usize]| {
            format!(
                "min {} / p10 {} / median {} / p90 {} / max {}",
                Self::quantile(v, 0.0),
                Self::quantile(v, 0.1),
                Self::quantile(v, 0.5),
                Self::quantile(v, 0.9),
                Self::quantile(v, 1.0)
            )
        };
        vec![
            format!("steps       {}  (T = {})", q(&self.steps), self.horizon),
            format!("active      {}  (up to the last motion above 2 mm)", q(&self.active)),
            format!(
                "fill        median {:.0} % of T; {:.1} to {:.1} windows of c = {}",
                100.0 * self.median_fill(),
                self.min_windows(),
                Self::quantile(&self.active, 1.0) as f64 / self.window as f64,
                self.window
            ),
        ]
    }
}

/// A set of demonstrations of one task.
#[derive(Clone, Debug, PartialEq)]
pub struct DemoSet {
    /// The task's name.
    pub task: String,
    /// What made the demos (`"rrt"`).
    pub generator: String,
    /// The seed they were made with.
    pub generator_seed: u64,
    /// Observation, goal and action dimensions.
    pub obs_dim: usize,
    /// Goal dimension.
    pub goal_dim: usize,
    /// Action dimension.
    pub action_dim: usize,
    /// The episodes.
    pub episodes: Vec<Episode>,
}

/// A demo file could not be read or written. Always names the file.
#[derive(Debug, thiserror::Error)]
#[error("{}: {kind}", .path.display())]
pub struct DemoError {
    /// The file (or the name a byte buffer was given, such as a dropped file's name).
    pub path: PathBuf,
    /// What is wrong.
    pub kind: DemoErrorKind,
}

/// What is wrong with a demo file.
#[derive(Debug, thiserror::Error)]
pub enum DemoErrorKind {
    /// The file could not be opened, read or written.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// Zero bytes, or no episodes.
    #[error("the file is empty ({0})")]
    Empty(&'static str),
    /// Not a readable zip archive: truncated or not an `.npz` at all.
    #[error("not a valid .npz archive (truncated or corrupt?): {0}")]
    NotAnArchive(String),
    /// A required array is absent.
    #[error("missing array `{0}`")]
    MissingArray(String),
    /// An array is present but unreadable or of the wrong dtype or shape.
    #[error("array `{name}`: {problem}")]
    BadArray {
        /// The array.
        name: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A version this code cannot read.
    #[error("format version {0} is not supported (this build reads version {FORMAT_VERSION})")]
    UnsupportedVersion(i64),
    /// The demos are of another task than the one asked for.
    #[error("the demos are for task `{found}`, expected `{expected}`")]
    WrongTask {
        /// The file's task.
        found: String,
        /// The task asked for.
        expected: String,
    },
    /// An array's dimension disagrees with the task.
    #[error("`{name}` has dimension {found}, task `{task}` expects {expected}")]
    WrongDimension {
        /// The array.
        name: String,
        /// Its last dimension.
        found: usize,
        /// The task's dimension.
        expected: usize,
        /// The task.
        task: String,
    },
    /// A NaN or infinite value.
    #[error("`{name}` holds a non-finite value ({value}) in episode {episode}, step {step}")]
    NotFinite {
        /// The array.
        name: String,
        /// The episode index.
        episode: usize,
        /// The step index.
        step: usize,
        /// The value.
        value: f32,
    },
    /// An episode's length is outside `1..=T`.
    #[error("episode {episode} has length {length}, expected 1..={max}")]
    BadLength {
        /// The episode index.
        episode: usize,
        /// Its length.
        length: i64,
        /// The padded length `T`.
        max: usize,
    },
    /// An episode's vectors do not have the set's dimensions (when writing).
    #[error("episode {0} is inconsistent: {1}")]
    Inconsistent(usize, String),
}

struct Named<'a>(&'a Path);

impl Named<'_> {
    fn err(&self, kind: impl Into<DemoErrorKind>) -> DemoError {
        DemoError { path: self.0.to_path_buf(), kind: kind.into() }
    }
}

impl fmt::Debug for Named<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

/// The arrays of format version 1, in the order they are written.
const ARRAYS: [&str; 10] = ["format_version", "task", "generator", "generator_seed", "layout", "lengths", "observations", "achieved_goals", "desired_goals", "actions"];

impl DemoSet {
    /// The longest episode's number of actions.
    pub fn max_len(&self) -> usize {
        self.episodes.iter().map(Episode::len).max().unwrap_or(0)
    }

    /// Reads a demo file; with `expected`, also checks the task name and dimensions.
    pub fn load(path: impl AsRef<Path>, expected: Option<&EnvSpec>) -> Result<Self, DemoError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| Named(path).err(e))?;
        Self::from_npz_bytes(path, &bytes, expected)
    }

    /// The task a demo file's bytes declare, read without its arrays (so a viewer can pick the
    /// task to check the whole file against); `name` is used in errors.
    pub fn task_of_npz_bytes(name: impl AsRef<Path>, bytes: &[u8]) -> Result<String, DemoError> {
        let named = Named(name.as_ref());
        let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).map_err(|e| named.err(DemoErrorKind::NotAnArchive(e.to_string())))?;
        let mut budget = UnpackBudget::for_archive(bytes.len());
        let npy = read_npy(&named, &mut zip, "task", &mut budget)?;
        scalar(&named, "task", npy)
    }

    /// Reads demos from the bytes of an `.npz` file; `name` is used in errors.
    pub fn from_npz_bytes(name: impl AsRef<Path>, bytes: &[u8], expected: Option<&EnvSpec>) -> Result<Self, DemoError> {
        let named = Named(name.as_ref());
        if bytes.is_empty() {
            return Err(named.err(DemoErrorKind::Empty("0 bytes")));
        }
        let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).map_err(|e| named.err(DemoErrorKind::NotAnArchive(e.to_string())))?;
        let mut budget = UnpackBudget::for_archive(bytes.len());
        let mut read = |name: &str| read_npy(&named, &mut zip, name, &mut budget);

        let version: i64 = scalar(&named, "format_version", read("format_version")?)?;
        if version != FORMAT_VERSION {
            return Err(named.err(DemoErrorKind::UnsupportedVersion(version)));
        }
        let task: String = scalar(&named, "task", read("task")?)?;
        if let Some(spec) = expected
            && task != spec.name
        {
            return Err(named.err(DemoErrorKind::WrongTask { found: task, expected: spec.name.to_owned() }));
        }
        let generator: String = scalar(&named, "generator", read("generator")?)?;
        let generator_seed: u64 = scalar(&named, "generator_seed", read("generator_seed")?)?;
        let (layout_shape, layouts) = array::<i64>(&named, "layout", read("layout")?)?;
        let (len_shape, lengths) = array::<i64>(&named, "lengths", read("lengths")?)?;
        let (obs_shape, obs) = array::<f32>(&named, "observations", read("observations")?)?;
        let (ag_shape, ag) = array::<f32>(&named, "achieved_goals", read("achieved_goals")?)?;
        let (dg_shape, dg) = array::<f32>(&named, "desired_goals", read("desired_goals")?)?;
        let (act_shape, act) = array::<f32>(&named, "actions", read("actions")?)?;

        expect_rank(&named, "layout", &layout_shape, 1)?;
        expect_rank(&named, "lengths", &len_shape, 1)?;
        for (name, shape) in [("observations", &obs_shape), ("achieved_goals", &ag_shape), ("desired_goals", &dg_shape), ("actions", &act_shape)] {
            expect_rank(&named, name, shape, 3)?;
        }
        let n = len_shape[0];
        if n == 0 {
            return Err(named.err(DemoErrorKind::Empty("no episodes")));
        }
        let t = act_shape[1];
        let (obs_dim, goal_dim, action_dim) = (obs_shape[2], ag_shape[2], act_shape[2]);
        // Each array's values were read and counted against its shape, so only `T + 1` can
        // overflow here (an `actions` array with no values can claim any `T`).
        let t_plus_1 = t.checked_add(1).ok_or_else(|| bad(&named, "actions", format!("shape {act_shape:?}: T is too large")))?;
        for (name, shape, want) in [
            ("layout", &layout_shape[..], vec![n]),
            ("observations", &obs_shape[..], vec![n, t_plus_1, obs_dim]),
            ("achieved_goals", &ag_shape[..], vec![n, t_plus_1, goal_dim]),
            ("desired_goals", &dg_shape[..], vec![n, t_plus_1, goal_dim]),
            ("actions", &act_shape[..], vec![n, t, action_dim]),
        ] {
            if shape != want.as_slice() {
                return Err(bad(&named, name, format!("shape {shape:?}, expected {want:?} (from `lengths` and `actions`)")));
            }
        }
        if let Some(spec) = expected {
            for (name, found, want) in [
                ("observations", obs_dim, spec.obs_dim),
                ("achieved_goals", goal_dim, spec.goal_dim),
                ("desired_goals", goal_dim, spec.goal_dim),
                ("actions", action_dim, spec.action_dim),
            ] {
                if found != want {
                    return Err(named.err(DemoErrorKind::WrongDimension { name: name.into(), found, expected: want, task: task.clone() }));
                }
            }
        }

        let mut episodes = Vec::with_capacity(n);
        for (i, (&length, &layout)) in lengths.iter().zip(&layouts).enumerate() {
            let len = usize::try_from(length).ok().filter(|l| (1..=t).contains(l));
            let Some(len) = len else {
                return Err(named.err(DemoErrorKind::BadLength { episode: i, length, max: t }));
            };
            let layout = u64::try_from(layout).map_err(|_| bad(&named, "layout", format!("episode {i} has negative layout {layout}")))?;
            let rows = |name: &str, data: &[f32], steps: usize, dim: usize, padded: usize| {
                let base = i * padded * dim;
                (0..steps)
                    .map(|s| {
                        let row = &data[base + s * dim..base + (s + 1) * dim];
                        if let Some(&value) = row.iter().find(|v| !v.is_finite()) {
                            return Err(named.err(DemoErrorKind::NotFinite { name: name.into(), episode: i, step: s, value }));
                        }
                        Ok(row.to_vec())
                    })
                    .collect::<Result<Vec<_>, _>>()
            };
            episodes.push(Episode {
                layout,
                observations: rows("observations", &obs, len + 1, obs_dim, t + 1)?,
                achieved_goals: rows("achieved_goals", &ag, len + 1, goal_dim, t + 1)?,
                desired_goals: rows("desired_goals", &dg, len + 1, goal_dim, t + 1)?,
                actions: rows("actions", &act, len, action_dim, t)?,
            });
        }
        Ok(Self { task, generator, generator_seed, obs_dim, goal_dim, action_dim, episodes })
    }

    /// Checks that every episode's vectors have the set's dimensions and finite values.
    fn check_consistent(&self) -> Result<(), DemoErrorKind> {
        for (i, e) in self.episodes.iter().enumerate() {
            let n = e.actions.len();
            if n == 0 {
                return Err(DemoErrorKind::Inconsistent(i, "no actions".into()));
            }
            for (what, rows, count, dim) in [
                ("observations", &e.observations, n + 1, self.obs_dim),
                ("achieved goals", &e.achieved_goals, n + 1, self.goal_dim),
                ("desired goals", &e.desired_goals, n + 1, self.goal_dim),
                ("actions", &e.actions, n, self.action_dim),
            ] {
                if rows.len() != count || rows.iter().any(|r| r.len() != dim) {
                    return Err(DemoErrorKind::Inconsistent(i, format!("{what} are not {count} rows of {dim}")));
                }
                for (step, row) in rows.iter().enumerate() {
                    if let Some(&value) = row.iter().find(|v| !v.is_finite()) {
                        return Err(DemoErrorKind::NotFinite { name: what.replace(' ', "_"), episode: i, step, value });
                    }
                }
            }
        }
        Ok(())
    }

    /// Encodes the demos as the bytes of an `.npz` file (deterministic).
    pub fn to_npz_bytes(&self) -> Result<Vec<u8>, DemoErrorKind> {
        self.check_consistent()?;
        if self.episodes.is_empty() {
            return Err(DemoErrorKind::Empty("no episodes"));
        }
        let n = self.episodes.len();
        let t = self.max_len();
        let pad = |rows_of: &dyn Fn(&Episode) -> &Vec<Vec<f32>>, steps: usize, dim: usize| {
            let mut out = vec![0.0f32; n * steps * dim];
            for (i, e) in self.episodes.iter().enumerate() {
                for (s, row) in rows_of(e).iter().enumerate() {
                    let at = (i * steps + s) * dim;
                    out[at..at + dim].copy_from_slice(row);
                }
            }
            out
        };
        let mut arrays: Vec<(&str, Vec<u8>)> = Vec::with_capacity(ARRAYS.len());
        arrays.push(("format_version", npy_scalar(&FORMAT_VERSION)?));
        arrays.push(("task", npy_str(&self.task)?));
        arrays.push(("generator", npy_str(&self.generator)?));
        arrays.push(("generator_seed", npy_scalar(&self.generator_seed)?));
        let layouts: Vec<i64> = self.episodes.iter().map(|e| e.layout as i64).collect();
        arrays.push(("layout", npy_array(&layouts, &[n as u64])?));
        let lengths: Vec<i64> = self.episodes.iter().map(|e| e.len() as i64).collect();
        arrays.push(("lengths", npy_array(&lengths, &[n as u64])?));
        let shape = |steps: usize, dim: usize| [n as u64, steps as u64, dim as u64];
        arrays.push(("observations", npy_array(&pad(&|e| &e.observations, t + 1, self.obs_dim), &shape(t + 1, self.obs_dim))?));
        arrays.push(("achieved_goals", npy_array(&pad(&|e| &e.achieved_goals, t + 1, self.goal_dim), &shape(t + 1, self.goal_dim))?));
        arrays.push(("desired_goals", npy_array(&pad(&|e| &e.desired_goals, t + 1, self.goal_dim), &shape(t + 1, self.goal_dim))?));
        arrays.push(("actions", npy_array(&pad(&|e| &e.actions, t, self.action_dim), &shape(t, self.action_dim))?));
        debug_assert!(arrays.iter().map(|a| a.0).eq(ARRAYS));

        let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
        let options = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated).last_modified_time(zip::DateTime::default()).unix_permissions(0o644);
        for (name, data) in arrays {
            zip.start_file(format!("{name}.npy"), options).map_err(zip_io)?;
            zip.write_all(&data)?;
        }
        Ok(zip.finish().map_err(zip_io)?.into_inner())
    }

    /// Writes the demos to `path` atomically: into a temporary file beside it, then renamed.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), DemoError> {
        let path = path.as_ref();
        let named = Named(path);
        let bytes = self.to_npz_bytes().map_err(|k| named.err(k))?;
        write_atomically(path, &bytes).map_err(|e| named.err(e))
    }
}

/// Writes `bytes` to a temporary file next to `path`, syncs it, and renames it over `path`,
/// so a crash never leaves a half-written file under the final name.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp_name = path.file_name().unwrap_or_default().to_os_string();
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    let result = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn zip_io(e: zip::result::ZipError) -> std::io::Error {
    std::io::Error::other(e)
}

fn bad(named: &Named<'_>, name: &str, problem: String) -> DemoError {
    named.err(DemoErrorKind::BadArray { name: name.to_owned(), problem })
}

/// How many bytes an archive may unpack to: at most [`UnpackBudget::FLOOR`] plus
/// [`UnpackBudget::RATIO`] times its own size, so a small crafted archive (a "zip bomb") cannot
/// take gigabytes of memory. The bundled demo files unpack to 1.5-44x their size (measured:
/// the maze's mostly-empty egocentric maps compress best).
struct UnpackBudget {
    left: u64,
}

impl UnpackBudget {
    /// Bytes any archive may unpack to, whatever its size.
    const FLOOR: u64 = 64 << 20;
    /// Further bytes per byte of archive.
    const RATIO: u64 = 200;

    fn for_archive(archive_bytes: usize) -> Self {
        Self { left: Self::FLOOR.saturating_add((archive_bytes as u64).saturating_mul(Self::RATIO)) }
    }
}

/// Unpacks `<name>.npy` from the archive within the budget and reads its header, after checking
/// that the header's shape fits the bytes that follow it (so no shape can overflow or make a
/// reader allocate more than the file holds).
fn read_npy(named: &Named<'_>, zip: &mut zip::ZipArchive<Cursor<&[u8]>>, name: &str, budget: &mut UnpackBudget) -> Result<npyz::NpyFile<Cursor<Vec<u8>>>, DemoError> {
    let entry = match zip.by_name(&format!("{name}.npy")) {
        Ok(entry) => entry,
        Err(zip::result::ZipError::FileNotFound) => return Err(named.err(DemoErrorKind::MissingArray(name.to_owned()))),
        Err(e) => return Err(named.err(DemoErrorKind::NotAnArchive(e.to_string()))),
    };
    let mut data = Vec::new();
    // One byte past the budget tells an entry that fits from one that does not.
    entry.take(budget.left.saturating_add(1)).read_to_end(&mut data).map_err(|e| named.err(DemoErrorKind::NotAnArchive(format!("`{name}.npy`: {e}"))))?;
    if data.len() as u64 > budget.left {
        return Err(named.err(DemoErrorKind::NotAnArchive(format!("`{name}.npy` unpacks to more than {} bytes, more than an archive of this size may hold", budget.left))));
    }
    budget.left -= data.len() as u64;
    let (shape, data_start) = npy_header_shape(&data).map_err(|problem| bad(named, name, format!("not a .npy array: {problem}")))?;
    let mut nonzero = 1_u64;
    for &d in shape.iter().filter(|&&d| d != 0) {
        nonzero = nonzero.checked_mul(d).ok_or_else(|| bad(named, name, format!("shape {shape:?} overflows")))?;
    }
    let values = if shape.contains(&0) { 0 } else { nonzero };
    let payload = (data.len() - data_start) as u64;
    if values > payload {
        return Err(bad(named, name, format!("shape {shape:?} needs {values} values, but only {payload} bytes follow the header")));
    }
    npyz::NpyFile::new(Cursor::new(data)).map_err(|e| bad(named, name, format!("not a .npy array: {e}")))
}

/// The `shape` of a `.npy` header and where its data starts; parsed here, before `npyz` sees
/// the file, because `npyz` multiplies the dimensions unchecked.
fn npy_header_shape(data: &[u8]) -> Result<(Vec<u64>, usize), String> {
    if data.len() < 10 || &data[..6] != b"\x93NUMPY" {
        return Err("no .npy magic".into());
    }
    let (len, start) = match data[6] {
        1 => (usize::from(u16::from_le_bytes([data[8], data[9]])), 10_usize),
        2 | 3 if data.len() >= 12 => (u32::from_le_bytes([data[8], data[9], data[10], data[11]]) as usize, 12),
        v => return Err(format!("unsupported .npy version {v}")),
    };
    let end = start.checked_add(len).filter(|&e| e <= data.len()).ok_or("the header runs past the end of the array")?;
    let header = std::str::from_utf8(&data[start..end]).map_err(|_| "the header is not text")?;
    let after = header.find("'shape'").map(|i| &header[i + "'shape'".len()..]).ok_or("the header has no 'shape'")?;
    let tuple = after.trim_start().strip_prefix(':').map(str::trim_start).and_then(|t| t.strip_prefix('(')).ok_or("'shape' is not a tuple")?;
    let tuple = &tuple[..tuple.find(')').ok_or("'shape' is not a tuple")?];
    let shape = tuple
        .split(',')
        .map(str::trim)
        .filter(|d| !d.is_empty())
        .map(|d| d.trim_end_matches('L').parse::<u64>().map_err(|_| format!("'shape' holds `{d}`, not a size")))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((shape, end))
}

fn expect_rank(named: &Named<'_>, name: &str, shape: &[usize], rank: usize) -> Result<(), DemoError> {
    if shape.len() == rank { Ok(()) } else { Err(bad(named, name, format!("has {} dimensions {shape:?}, expected {rank}", shape.len()))) }
}

fn scalar<T: npyz::Deserialize>(named: &Named<'_>, name: &str, file: npyz::NpyFile<Cursor<Vec<u8>>>) -> Result<T, DemoError> {
    if !file.shape().is_empty() {
        return Err(bad(named, name, format!("shape {:?}, expected a scalar", file.shape())));
    }
    let dtype = file.dtype();
    let mut values = file.into_vec::<T>().map_err(|e| bad(named, name, format!("dtype {}: {e}", dtype.descr())))?;
    values.pop().ok_or_else(|| bad(named, name, "no value".into()))
}

fn array<T: npyz::Deserialize>(named: &Named<'_>, name: &str, file: npyz::NpyFile<Cursor<Vec<u8>>>) -> Result<(Vec<usize>, Vec<T>), DemoError> {
    let shape: Vec<usize> = file.shape().iter().map(|&d| d as usize).collect();
    if file.order() != npyz::Order::C {
        return Err(bad(named, name, "Fortran order is not supported".into()));
    }
    let dtype = file.dtype();
    let values = file.into_vec::<T>().map_err(|e| bad(named, name, format!("dtype {}: {e}", dtype.descr())))?;
    if values.len() != shape.iter().product::<usize>() {
        return Err(bad(named, name, format!("{} values for shape {shape:?}", values.len())));
    }
    Ok((shape, values))
}

fn npy_scalar<T: npyz::AutoSerialize>(value: &T) -> std::io::Result<Vec<u8>> {
    let mut buf = Vec::new();
    let mut w = npyz::WriteOptions::new().default_dtype().shape(&[]).writer(&mut buf).begin_nd()?;
    w.push(value)?;
    w.finish()?;
    Ok(buf)
}

fn npy_str(value: &str) -> std::io::Result<Vec<u8>> {
    let units = value.chars().count().max(1) as u64;
    let type_str: npyz::TypeStr = format!("<U{units}").parse().map_err(std::io::Error::other)?;
    let dtype = npyz::DType::Plain(type_str);
    let mut buf = Vec::new();
    let mut w = npyz::WriteOptions::<str>::new().dtype(dtype).shape(&[]).writer(&mut buf).begin_nd()?;
    w.push(value)?;
    w.finish()?;
    Ok(buf)
}

fn npy_array<T: npyz::AutoSerialize>(values: &[T], shape: &[u64]) -> std::io::Result<Vec<u8>> {
    let mut buf = Vec::new();
    let mut w = npyz::WriteOptions::new().default_dtype().shape(shape).writer(&mut buf).begin_nd()?;
    for v in values {
        w.push(v)?;
    }
    w.finish()?;
    Ok(buf)
}
