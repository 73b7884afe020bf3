//! Demo files as numpy arrays, and back.

use std::path::PathBuf;

use crisp_env::TaskKind;
use crisp_expert::demo::{DemoSet, Episode};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::conversion::FromPyObjectOwned;
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::value_error;

/// Loads a demo file with the Rust loader: every array's presence, dtype, shape and values, and
/// its dimensions against the task the file names.
pub(crate) fn load(path: PathBuf) -> PyResult<(TaskKind, DemoSet)> {
    let bytes = std::fs::read(&path).map_err(|e| PyOSError::new_err(format!("{}: {e}", path.display())))?;
    let name = DemoSet::task_of_npz_bytes(&path, &bytes).map_err(value_error)?;
    let task = crate::task(&name).map_err(|e| value_error(format!("{}: {e}", path.display())))?;
    let demos = DemoSet::from_npz_bytes(&path, &bytes, Some(task.make().spec())).map_err(value_error)?;
    Ok((task, demos))
}

/// The dimensions of demos built from arrays (not a file, so not the loader's) against `task`'s.
fn check_dims(demos: &DemoSet, task: TaskKind) -> Result<(), String> {
    let env = task.make();
    let spec = env.spec();
    for (what, found, want) in [("observation", demos.obs_dim, spec.obs_dim), ("goal", demos.goal_dim, spec.goal_dim), ("action", demos.action_dim, spec.action_dim)] {
        if found != want {
            return Err(format!("{what}s have {found} values; task {task} has {want}"));
        }
    }
    Ok(())
}

/// Rows `0..count` of episode `i` of a padded `(N, steps, dim)` array.
fn rows(data: &[f32], i: usize, steps: usize, dim: usize, count: usize) -> Vec<Vec<f32>> {
    (0..count).map(|s| data[(i * steps + s) * dim..(i * steps + s + 1) * dim].to_vec()).collect()
}

fn item<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    d.get_item(key)?.ok_or_else(|| value_error(format!("demos: no {key:?}")))?.extract::<T>().map_err(|e| {
        let e: PyErr = e.into();
        value_error(format!("demos[{key:?}]: {e}"))
    })
}

/// Demos from a path (`str` or `os.PathLike`) or from the dict [`load_demos`] returns; every
/// value checked as the file loader checks it.
pub(crate) fn demos_of(obj: &Bound<'_, PyAny>) -> PyResult<(TaskKind, DemoSet)> {
    let Ok(d) = obj.cast::<PyDict>() else {
        let path: PathBuf = obj.extract().map_err(|_| value_error("demos: expected a path or the dict load_demos returns"))?;
        return load(path);
    };
    let task_name: String = item(d, "task")?;
    let task = crate::task(&task_name)?;
    let generator: String = item(d, "generator")?;
    let generator_seed: u64 = item(d, "generator_seed")?;
    let layout: PyReadonlyArray1<'_, i64> = item(d, "layout")?;
    let lengths: PyReadonlyArray1<'_, i64> = item(d, "lengths")?;
    let arrays: Vec<PyReadonlyArray3<'_, f32>> = ["observations", "achieved_goals", "desired_goals", "actions"].iter().map(|k| item(d, k)).collect::<PyResult<_>>()?;
    let n = lengths.len();
    let shapes: Vec<[usize; 3]> = arrays.iter().map(|a| [a.shape()[0], a.shape()[1], a.shape()[2]]).collect();
    let t = shapes[3][1];
    if layout.len() != n || shapes.iter().any(|s| s[0] != n) || shapes[..3].iter().any(|s| s[1] != t + 1) || shapes[1][2] != shapes[2][2] {
        return Err(value_error(format!("demos: shapes {shapes:?} for {n} episodes of at most T actions: expected (N, T+1, O), (N, T+1, G) twice, (N, T, A)")));
    }
    let [o, g, a] = [shapes[0][2], shapes[1][2], shapes[3][2]];
    let data: Vec<Vec<f32>> = arrays.iter().map(|x| x.as_array().iter().copied().collect()).collect();
    let (layout, lengths) = (layout.as_array().to_vec(), lengths.as_array().to_vec());
    let mut episodes = Vec::with_capacity(n);
    for i in 0..n {
        let len = usize::try_from(lengths[i])
            .ok()
            .filter(|l| (1..=t).contains(l))
            .ok_or_else(|| value_error(format!("demos: episode {i} has length {}, expected 1..={t}", lengths[i])))?;
        let layout = u64::try_from(layout[i]).map_err(|_| value_error(format!("demos: episode {i} has negative layout {}", layout[i])))?;
        episodes.push(Episode {
            layout,
            observations: rows(&data[0], i, t + 1, o, len + 1),
            achieved_goals: rows(&data[1], i, t + 1, g, len + 1),
            desired_goals: rows(&data[2], i, t + 1, g, len + 1),
            actions: rows(&data[3], i, t, a, len),
        });
    }
    let demos = DemoSet { task: task_name, generator, generator_seed, obs_dim: o, goal_dim: g, action_dim: a, episodes };
    // The file codec's own checks (finite values, consistent rows), then the task's dimensions.
    demos.to_npz_bytes().map_err(|e| value_error(format!("demos: {e}")))?;
    check_dims(&demos, task).map_err(|e| value_error(format!("demos: {e}")))?;
    Ok((task, demos))
}

/// The arrays of a demo file, as `numpy.load` names them: `format_version`, `task`,
/// `generator`, `generator_seed` (scalars), `layout`, `lengths` (int64, `(N,)`), and the
/// zero-padded float32 `observations`, `achieved_goals`, `desired_goals` (`(N, T+1, ·)`) and
/// `actions` (`(N, T, A)`). The file is checked by the Rust loader first.
#[pyfunction]
pub fn load_demos(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let (_, demos) = load(path)?;
    let d = PyDict::new(py);
    d.set_item("format_version", crisp_expert::demo::FORMAT_VERSION)?;
    d.set_item("task", &demos.task)?;
    d.set_item("generator", &demos.generator)?;
    d.set_item("generator_seed", demos.generator_seed)?;
    let n = demos.episodes.len();
    let t = demos.max_len();
    d.set_item("layout", PyArray1::from_vec(py, demos.episodes.iter().map(|e| e.layout as i64).collect::<Vec<_>>()))?;
    d.set_item("lengths", PyArray1::from_vec(py, demos.episodes.iter().map(|e| e.len() as i64).collect::<Vec<_>>()))?;
    let padded = |rows_of: &dyn Fn(&Episode) -> &Vec<Vec<f32>>, steps: usize, dim: usize| {
        let mut out = vec![0.0f32; n * steps * dim];
        for (i, e) in demos.episodes.iter().enumerate() {
            for (s, row) in rows_of(e).iter().enumerate() {
                out[(i * steps + s) * dim..(i * steps + s + 1) * dim].copy_from_slice(row);
            }
        }
        PyArray1::from_vec(py, out).reshape(vec![n, steps, dim])
    };
    d.set_item("observations", padded(&|e| &e.observations, t + 1, demos.obs_dim)?)?;
    d.set_item("achieved_goals", padded(&|e| &e.achieved_goals, t + 1, demos.goal_dim)?)?;
    d.set_item("desired_goals", padded(&|e| &e.desired_goals, t + 1, demos.goal_dim)?)?;
    d.set_item("actions", padded(&|e| &e.actions, t, demos.action_dim)?)?;
    Ok(d)
}
