//! A trained low level from Python: `Primitive(path)` acts as PIP and the workbench roll it out.

use std::path::PathBuf;

use crisp::pip::Primitive as _;
use crisp::primitive::TrainedPrimitive;
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::value_error;

/// A frozen low-level policy with its normalizers: a `.safetensors` policy file, or a run
/// folder or checkpoint (its latest primitive). Deterministic actions `tanh(mu)`.
#[pyclass(name = "Primitive", module = "crisp_workbench._native")]
pub struct PyPrimitive {
    inner: TrainedPrimitive,
}

#[pymethods]
impl PyPrimitive {
    #[new]
    fn new(path: PathBuf) -> PyResult<Self> {
        let inner = if path.is_dir() {
            TrainedPrimitive::from_checkpoint(&path).map(|(_, p)| p).map_err(|e| value_error(format!("{}: {e}", path.display())))?
        } else {
            TrainedPrimitive::load(&path).map_err(value_error)?
        };
        Ok(Self { inner })
    }

    /// The task it was trained on.
    #[getter]
    fn task(&self) -> &'static str {
        self.inner.task.name()
    }

    /// Where it came from ("crisp-irl seed 0, epoch 300").
    #[getter]
    fn label(&self) -> &str {
        &self.inner.label
    }

    /// The training epoch it was taken at.
    #[getter]
    fn epoch(&self) -> usize {
        self.inner.epoch
    }

    /// The action toward `subgoal` from the state `observation` (the task's full observation).
    fn act<'py>(&self, py: Python<'py>, observation: PyReadonlyArray1<'py, f32>, subgoal: PyReadonlyArray1<'py, f32>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let (o, g) = (observation.as_array().to_vec(), subgoal.as_array().to_vec());
        self.check(o.len(), g.len())?;
        Ok(PyArray1::from_vec(py, self.inner.act(&o, &g)))
    }

    /// Actions for rows of observations `(N, obs_dim)` and subgoals `(N, goal_dim)`.
    fn act_batch<'py>(&self, py: Python<'py>, observations: PyReadonlyArray2<'py, f32>, subgoals: PyReadonlyArray2<'py, f32>) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let (os, gs) = (observations.shape().to_vec(), subgoals.shape().to_vec());
        if os[0] != gs[0] {
            return Err(value_error(format!("{} observations and {} subgoals", os[0], gs[0])));
        }
        self.check(os[1], gs[1])?;
        let (o, g) = (observations.as_array(), subgoals.as_array());
        let mut out = Vec::new();
        for (row, goal) in o.rows().into_iter().zip(g.rows()) {
            out.extend(self.inner.act(&row.to_vec(), &goal.to_vec()));
        }
        let n = os[0];
        let a = out.len().checked_div(n).unwrap_or(0);
        PyArray1::from_vec(py, out).reshape(vec![n, a])
    }
}

impl PyPrimitive {
    fn check(&self, o: usize, g: usize) -> PyResult<()> {
        match self.inner.input_dims() {
            Some(dims) if dims != (o, g) => Err(value_error(format!("a {o}-D observation and a {g}-D subgoal; this primitive takes {} and {}", dims.0, dims.1))),
            _ => Ok(()),
        }
    }
}
