//! The tasks, one instance ([`PyEnv`]) or many stepped in parallel ([`PyVecEnv`]).

use std::sync::{Mutex, MutexGuard};

use crisp_env::{Env, EnvSpec, Observation, Projection, TaskKind};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

use crate::value_error;

/// An observation as `(observation, achieved_goal, desired_goal)` float32 arrays.
pub(crate) type ObsArrays<'py> = (Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>);

pub(crate) fn obs_arrays(py: Python<'_>, o: Observation) -> ObsArrays<'_> {
    (PyArray1::from_vec(py, o.observation), PyArray1::from_vec(py, o.achieved_goal), PyArray1::from_vec(py, o.desired_goal))
}

/// What one step returns: the observation, the reward, terminated, truncated, success, and the
/// distance to the goal in the task's metric.
type StepTuple<'py> = (Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>, f32, bool, bool, bool, f32);

fn spec_dict<'py>(py: Python<'py>, task: TaskKind, spec: &EnvSpec) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", spec.name)?;
    d.set_item("obs_dim", spec.obs_dim)?;
    d.set_item("goal_dim", spec.goal_dim)?;
    d.set_item("action_dim", spec.action_dim)?;
    for (key, values) in [
        ("action_low", &spec.action_low),
        ("action_high", &spec.action_high),
        ("obs_low", &spec.obs_low),
        ("obs_high", &spec.obs_high),
        ("goal_low", &spec.goal_low),
        ("goal_high", &spec.goal_high),
    ] {
        d.set_item(key, PyArray1::from_slice(py, values))?;
    }
    d.set_item("distance_threshold", spec.distance_threshold)?;
    d.set_item("distance_unit", task.distance_unit())?;
    d.set_item("max_episode_steps", spec.max_episode_steps)?;
    d.set_item("low_level_horizon", spec.low_level_horizon)?;
    d.set_item("high_level_horizon", spec.high_level_horizon)?;
    Ok(d)
}

/// Rows of `goals` (shape `(..., goal_dim)`), and the shape before the last axis.
fn goal_rows(what: &str, goals: &PyReadonlyArrayDyn<'_, f32>, goal_dim: usize) -> PyResult<(Vec<usize>, Vec<f32>)> {
    let shape = goals.shape().to_vec();
    let Some((&last, prefix)) = shape.split_last() else {
        return Err(value_error(format!("{what} is a scalar; expected shape (..., {goal_dim})")));
    };
    if last != goal_dim {
        return Err(value_error(format!("{what} has shape {shape:?}; its last axis must be the goal's {goal_dim} values")));
    }
    Ok((prefix.to_vec(), goals.as_array().iter().copied().collect()))
}

fn lock(env: &Mutex<Box<dyn Env>>) -> MutexGuard<'_, Box<dyn Env>> {
    // A panic inside a step would poison the lock; the env is still a valid value, so go on.
    env.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// One instance of a task: `Env(task)`. The methods mirror the Rust `Env` trait.
#[pyclass(name = "Env", module = "crisp_workbench._native")]
pub struct PyEnv {
    task: TaskKind,
    spec: EnvSpec,
    env: Mutex<Box<dyn Env>>,
}

#[pymethods]
impl PyEnv {
    #[new]
    fn new(task: &str) -> PyResult<Self> {
        let task = crate::task(task)?;
        let env = task.make();
        Ok(Self { task, spec: env.spec().clone(), env: Mutex::new(env) })
    }

    /// The task's name.
    #[getter]
    fn task(&self) -> &'static str {
        self.task.name()
    }

    /// The task's dimensions, bounds, threshold and horizons, as a dict.
    #[getter]
    fn spec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spec_dict(py, self.task, &self.spec)
    }

    /// Starts instance `instance` (the seed of its layout, start and goal).
    fn reset<'py>(&self, py: Python<'py>, instance: u64) -> ObsArrays<'py> {
        obs_arrays(py, lock(&self.env).reset(instance))
    }

    /// Puts the task in the state an observation describes, with `desired_goal` as the goal.
    fn reset_to_state<'py>(&self, py: Python<'py>, observation: PyReadonlyArray1<'py, f32>, desired_goal: PyReadonlyArray1<'py, f32>) -> PyResult<ObsArrays<'py>> {
        let (o, g) = (observation.as_array().to_vec(), desired_goal.as_array().to_vec());
        lock(&self.env).reset_to_state(&o, &g).map(|obs| obs_arrays(py, obs)).map_err(value_error)
    }

    /// The current observation.
    fn observe<'py>(&self, py: Python<'py>) -> ObsArrays<'py> {
        obs_arrays(py, lock(&self.env).observe())
    }

    /// One step: `(observation, achieved_goal, desired_goal, reward, terminated, truncated,
    /// success, distance)`.
    fn step<'py>(&self, py: Python<'py>, action: PyReadonlyArray1<'py, f32>) -> PyResult<StepTuple<'py>> {
        let action = action.as_array().to_vec();
        let mut env = lock(&self.env);
        let step = env.step(&action).map_err(value_error)?;
        let distance = env.distance_to_goal(&step.obs.achieved_goal, &step.obs.desired_goal);
        let (o, a, d) = obs_arrays(py, step.obs);
        Ok((o, a, d, step.reward, step.terminated, step.truncated, step.success, distance))
    }

    /// The sparse reward (0 on success, -1 otherwise) of each pair of goals, shapes
    /// `(..., goal_dim)` each; returns shape `(...)`.
    fn compute_reward<'py>(
        &self,
        py: Python<'py>,
        achieved_goal: PyReadonlyArrayDyn<'py, f32>,
        desired_goal: PyReadonlyArrayDyn<'py, f32>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        self.pairwise(py, &achieved_goal, &desired_goal, |env, a, d| env.compute_reward(a, d))
    }

    /// The distance of each pair of goals in the task's goal metric (per element on the
    /// kitchen); shapes as `compute_reward`.
    fn distance<'py>(&self, py: Python<'py>, achieved_goal: PyReadonlyArrayDyn<'py, f32>, desired_goal: PyReadonlyArrayDyn<'py, f32>) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        self.pairwise(py, &achieved_goal, &desired_goal, |env, a, d| env.distance_to_goal(a, d))
    }

    /// The scene as an RGB image, shape `(height, width, 3)`, uint8: the workbench's
    /// orthographic view (`projection`: "top", "front" or "side"; default the task's own).
    #[pyo3(signature = (width = 480, height = 480, projection = None))]
    fn render<'py>(&self, py: Python<'py>, width: u32, height: u32, projection: Option<&str>) -> PyResult<Bound<'py, PyArrayDyn<u8>>> {
        let projection = match projection {
            None => Projection::for_task(self.task),
            Some("top") => Projection::Top,
            Some("front") => Projection::Front,
            Some("side") => Projection::Side,
            Some(other) => return Err(value_error(format!("projection {other:?}: expected top, front or side"))),
        };
        let scene = lock(&self.env).scene();
        let image = crisp_record::raster::render_scene(&scene, projection, width, height).map_err(value_error)?;
        PyArray1::from_vec(py, image.pixels).reshape(vec![height as usize, width as usize, 3])
    }
}

impl PyEnv {
    fn pairwise<'py>(
        &self,
        py: Python<'py>,
        achieved: &PyReadonlyArrayDyn<'py, f32>,
        desired: &PyReadonlyArrayDyn<'py, f32>,
        f: impl Fn(&dyn Env, &[f32], &[f32]) -> f32,
    ) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let g = self.spec.goal_dim;
        let (shape, a) = goal_rows("achieved_goal", achieved, g)?;
        let (other, d) = goal_rows("desired_goal", desired, g)?;
        if shape != other {
            return Err(value_error(format!("achieved_goal has batch shape {shape:?}, desired_goal {other:?}; they must match")));
        }
        let env = lock(&self.env);
        let out: Vec<f32> = a.chunks(g).zip(d.chunks(g)).map(|(a, d)| f(env.as_ref(), a, d)).collect();
        PyArray1::from_vec(py, out).reshape(shape)
    }
}

/// What one parallel step returns, stacked over the N instances.
type VecStep<'py> = (
    Bound<'py, PyArrayDyn<f32>>,
    Bound<'py, PyArrayDyn<f32>>,
    Bound<'py, PyArrayDyn<f32>>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<f32>>,
);

/// One row of a parallel step: observation, reward, `[terminated, truncated, success]`, distance.
type RowStep = (Observation, f32, [bool; 3], f32);

/// Stacked observations: `(N, obs_dim)`, `(N, goal_dim)`, `(N, goal_dim)`.
type VecObs<'py> = (Bound<'py, PyArrayDyn<f32>>, Bound<'py, PyArrayDyn<f32>>, Bound<'py, PyArrayDyn<f32>>);

fn stack<'py>(py: Python<'py>, spec: &EnvSpec, obs: Vec<Observation>) -> PyResult<VecObs<'py>> {
    let n = obs.len();
    let mut o = Vec::with_capacity(n * spec.obs_dim);
    let mut a = Vec::with_capacity(n * spec.goal_dim);
    let mut d = Vec::with_capacity(n * spec.goal_dim);
    for x in obs {
        o.extend(x.observation);
        a.extend(x.achieved_goal);
        d.extend(x.desired_goal);
    }
    Ok((
        PyArray1::from_vec(py, o).reshape(vec![n, spec.obs_dim])?,
        PyArray1::from_vec(py, a).reshape(vec![n, spec.goal_dim])?,
        PyArray1::from_vec(py, d).reshape(vec![n, spec.goal_dim])?,
    ))
}

/// `n` instances of one task, stepped together on rayon's threads with the GIL released:
/// `VecEnv(task, n)`.
#[pyclass(name = "VecEnv", module = "crisp_workbench._native")]
pub struct PyVecEnv {
    task: TaskKind,
    spec: EnvSpec,
    envs: Mutex<Vec<Box<dyn Env>>>,
}

#[pymethods]
impl PyVecEnv {
    #[new]
    fn new(task: &str, n: usize) -> PyResult<Self> {
        let task = crate::task(task)?;
        if n == 0 || n > 4096 {
            return Err(value_error(format!("n = {n}: a vector env holds 1..=4096 instances")));
        }
        let envs: Vec<Box<dyn Env>> = (0..n).map(|_| task.make()).collect();
        Ok(Self { task, spec: envs[0].spec().clone(), envs: Mutex::new(envs) })
    }

    /// The number of instances.
    fn __len__(&self) -> usize {
        self.envs.lock().unwrap_or_else(std::sync::PoisonError::into_inner).len()
    }

    /// The task's name.
    #[getter]
    fn task(&self) -> &'static str {
        self.task.name()
    }

    /// The task's spec, as `Env.spec`.
    #[getter]
    fn spec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spec_dict(py, self.task, &self.spec)
    }

    /// Resets instance `i` of the vector to task instance `instance`; returns its observation.
    fn reset_one<'py>(&self, py: Python<'py>, i: usize, instance: u64) -> PyResult<ObsArrays<'py>> {
        let mut envs = self.envs.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let n = envs.len();
        let env = envs.get_mut(i).ok_or_else(|| value_error(format!("index {i}: the vector holds {n}")))?;
        Ok(obs_arrays(py, env.reset(instance)))
    }

    /// Resets every instance, the `i`-th to task instance `instances[i]`.
    fn reset<'py>(&self, py: Python<'py>, instances: Vec<u64>) -> PyResult<VecObs<'py>> {
        let mut envs = self.envs.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if instances.len() != envs.len() {
            return Err(value_error(format!("{} instances for a vector of {}", instances.len(), envs.len())));
        }
        let envs: &mut Vec<Box<dyn Env>> = &mut envs;
        let obs: Vec<Observation> = py.detach(|| envs.par_iter_mut().zip(instances).map(|(env, k)| env.reset(k)).collect());
        stack(py, &self.spec, obs)
    }

    /// Steps instance `i` with `actions[i]` for every `i` with `active[i]` (default: all), in
    /// parallel. Inactive rows return their current observation, reward 0 and all flags
    /// false. Returns stacked `(observation, achieved_goal, desired_goal, reward, terminated,
    /// truncated, success, distance)`.
    #[pyo3(signature = (actions, active = None))]
    fn step<'py>(&self, py: Python<'py>, actions: PyReadonlyArray2<'py, f32>, active: Option<Vec<bool>>) -> PyResult<VecStep<'py>> {
        let mut envs = self.envs.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let n = envs.len();
        let shape = actions.shape();
        if shape != [n, self.spec.action_dim] {
            return Err(value_error(format!("actions have shape {shape:?}, expected ({n}, {})", self.spec.action_dim)));
        }
        let active = active.unwrap_or_else(|| vec![true; n]);
        if active.len() != n {
            return Err(value_error(format!("active has {} entries for a vector of {n}", active.len())));
        }
        let rows: Vec<Vec<f32>> = actions.as_array().rows().into_iter().map(|r| r.to_vec()).collect();
        let envs: &mut Vec<Box<dyn Env>> = &mut envs;
        let results: Vec<Result<RowStep, String>> = py.detach(|| {
            envs.par_iter_mut()
                .zip(rows)
                .zip(active)
                .enumerate()
                .map(|(i, ((env, action), on))| {
                    if !on {
                        return Ok((env.observe(), 0.0, [false; 3], 0.0));
                    }
                    let step = env.step(&action).map_err(|e| format!("instance {i}: {e}"))?;
                    let distance = env.distance_to_goal(&step.obs.achieved_goal, &step.obs.desired_goal);
                    Ok((step.obs, step.reward, [step.terminated, step.truncated, step.success], distance))
                })
                .collect()
        });
        let mut obs = Vec::with_capacity(n);
        let (mut reward, mut terminated, mut truncated, mut success, mut distance) = (vec![], vec![], vec![], vec![], vec![]);
        for r in results {
            let (o, rew, [te, tr, su], dist) = r.map_err(value_error)?;
            obs.push(o);
            reward.push(rew);
            terminated.push(te);
            truncated.push(tr);
            success.push(su);
            distance.push(dist);
        }
        let (o, a, d) = stack(py, &self.spec, obs)?;
        Ok((
            o,
            a,
            d,
            PyArray1::from_vec(py, reward),
            PyArray1::from_vec(py, terminated),
            PyArray1::from_vec(py, truncated),
            PyArray1::from_vec(py, success),
            PyArray1::from_vec(py, distance),
        ))
    }
}
