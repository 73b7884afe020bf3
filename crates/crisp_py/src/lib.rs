//! `crisp_workbench._native`: the Rust side of CRISP Workbench's Python package.
//!
//! Part of CRISP Workbench. The Python package (`crates/crisp_py/python/crisp_workbench/`) wraps
//! this module in Gymnasium environments; this side holds what must be fast or exact:
//! - [`env::PyEnv`]: one task instance, stepped and reset exactly as the trainer does, with each
//!   task's goal metric vectorized over batches for `compute_reward`, and `render()` from the
//!   scene description the workbench draws (`crisp_record::raster`);
//! - [`env::PyVecEnv`]: N instances of a task stepped on rayon with the GIL released;
//! - [`demos`]: demo files as the numpy arrays of their `.npz` arrays, checked by the Rust loader;
//! - [`primitive::PyPrimitive`]: a trained low level (a policy file or a run's), acting as PIP
//!   rolls it out;
//! - [`parse`]: PIP (Algorithm 1, `crisp::pip`) on demos with the hand-made primitive or a run's
//!   learned one, traces as Python objects.
//!
//! Bad input (an unknown task, wrong dimensions, NaN, a malformed file) raises `ValueError` (or
//! `OSError` for a file that cannot be read) with the Rust error's message; nothing panics.

// PyO3's macros expand to the unsafe FFI glue of the CPython ABI; this crate writes no unsafe
// code of its own.
#![allow(unsafe_code)]
// PyO3 extracts each argument into an owned value (a borrowed numpy array is `PyReadonlyArray`,
// taken by value); the methods read them without consuming them.
#![allow(clippy::needless_pass_by_value)]

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

pub mod demos;
pub mod env;
pub mod parse;
pub mod primitive;

/// A Rust error as a Python `ValueError`.
pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The task named `name`, or a `ValueError` listing the known ones.
pub(crate) fn task(name: &str) -> PyResult<crisp_env::TaskKind> {
    name.parse().map_err(value_error)
}

/// Every task's name: the paper's six, then the other variants.
#[pyfunction]
fn tasks() -> Vec<&'static str> {
    crisp_env::TaskKind::ALL.iter().map(|t| t.name()).collect()
}

/// The instance index of the `k`-th instance of `split` ("train", "test" or "validation"):
/// the seed `reset(instance)` takes, as the trainer and the evaluator draw them.
#[pyfunction]
fn instance(split: &str, k: u64) -> PyResult<u64> {
    let split = match split {
        "train" => crisp_env::Split::Train,
        "test" => crisp_env::Split::Test,
        "validation" | "val" => crisp_env::Split::Validation,
        other => return Err(value_error(format!("split {other:?}: expected train, test or validation"))),
    };
    Ok(split.instance(k))
}

#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(tasks, m)?)?;
    m.add_function(wrap_pyfunction!(instance, m)?)?;
    m.add_class::<env::PyEnv>()?;
    m.add_class::<env::PyVecEnv>()?;
    m.add_class::<primitive::PyPrimitive>()?;
    m.add_function(wrap_pyfunction!(demos::load_demos, m)?)?;
    m.add_function(wrap_pyfunction!(parse::parse, m)?)?;
    Ok(())
}
