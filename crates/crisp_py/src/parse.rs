//! PIP from Python: `parse(demos, primitive, variant)` returns what `crisp parse` prints, as
//! Python objects for notebooks.

use std::path::PathBuf;

use crisp::pip::{Parsed, PipVariant};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::value_error;

fn rows_array<'py>(py: Python<'py>, rows: &[&[f32]], dim: usize) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f32> = rows.iter().flat_map(|r| r.iter().copied()).collect();
    Ok(PyArray1::from_vec(py, flat).reshape(vec![rows.len(), dim])?.into_any())
}

fn variant_of(variant: &Bound<'_, PyAny>) -> PyResult<PipVariant> {
    if let Ok(k) = variant.extract::<usize>() {
        return if k > 0 { Ok(PipVariant::FixedWindow { k }) } else { Err(value_error("variant: a window of 0 demo states")) };
    }
    let s: String = variant.extract().map_err(|_| value_error("variant: expected \"paper\", \"authors\", \"window:K\" or an int K"))?;
    s.parse().map_err(|e: String| value_error(format!("variant: {e}")))
}

fn trace_dict<'py>(py: Python<'py>, parsed: &Parsed, goal_dim: usize) -> PyResult<Bound<'py, PyDict>> {
    let t = &parsed.trace;
    let d = PyDict::new(py);
    d.set_item("demo", t.demo)?;
    d.set_item("segments", t.segments.iter().map(|s| (s.start, s.end)).collect::<Vec<_>>())?;
    let attempts = PyList::empty(py);
    for a in &t.attempts {
        let x = PyDict::new(py);
        x.set_item("from", a.from)?;
        x.set_item("candidate", a.candidate)?;
        x.set_item("reached", a.reached)?;
        x.set_item("closest_distance", a.closest_distance)?;
        x.set_item("steps_used", a.steps_used)?;
        let path: Vec<&[f32]> = a.path.iter().map(Vec::as_slice).collect();
        x.set_item("path", rows_array(py, &path, goal_dim)?)?;
        attempts.append(x)?;
    }
    d.set_item("attempts", attempts)?;
    let subgoals: Vec<&[f32]> = parsed.transitions.iter().map(|s| s.subgoal.as_slice()).collect();
    d.set_item("subgoals", rows_array(py, &subgoals, goal_dim)?)?;
    d.set_item("transitions", parsed.transitions.iter().map(|s| (s.from, s.to)).collect::<Vec<_>>())?;
    Ok(d)
}

/// PIP on `demos` (a path or the dict `load_demos` returns) with `primitive`: "hand-made" (the
/// task's scripted primitive, the PIP settings of `crisp parse --hand-made`), a `.safetensors`
/// policy file (its primitive, the task's PIP settings), or a run folder or checkpoint of a
/// trained run (its learned low level and its PIP settings). `variant`
/// overrides the parser: "paper" (Algorithm 1), "authors", "window:K" or an int K. Returns one
/// dict per demo: `demo`, `segments` (`[(start, end)]`), `attempts` (`[{from, candidate,
/// reached, closest_distance, steps_used, path}]`, each path of shape `(steps + 1, goal_dim)`),
/// `subgoals` (labels of `D_g`, `(k, goal_dim)`) and `transitions` (`[(from, to)]`).
#[pyfunction]
#[pyo3(signature = (demos, primitive = "hand-made", variant = None))]
pub fn parse<'py>(py: Python<'py>, demos: &Bound<'py, PyAny>, primitive: &str, variant: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyList>> {
    let (task, demos) = crate::demos::demos_of(demos)?;
    let variant = variant.map(variant_of).transpose()?;
    let parsed: Vec<Parsed> = if primitive == "hand-made" {
        let crisp::oracle::HandMade { primitive, mut pip, .. } = crisp::oracle::HandMade::for_task(task);
        if let Some(v) = variant {
            pip.variant = v;
        }
        let make = move || task.make();
        py.detach(|| crisp::pip::parse_all(&demos.episodes, &make, primitive.as_ref(), &pip)).map_err(value_error)?
    } else if std::path::Path::new(primitive).is_file() {
        // A policy file: its primitive under the task's own PIP settings.
        let policy = crisp::primitive::TrainedPrimitive::load(std::path::Path::new(primitive)).map_err(value_error)?;
        if policy.task != task {
            return Err(value_error(format!("primitive {primitive:?} was trained on {}, the demos are {task}", policy.task)));
        }
        let mut pip = crisp::oracle::HandMade::for_task(task).pip;
        if let Some(v) = variant {
            pip.variant = v;
        }
        let make = move || task.make();
        py.detach(|| crisp::pip::parse_all(&demos.episodes, &make, &policy, &pip)).map_err(value_error)?
    } else {
        let dir = crisp::checkpoint::resolve(&PathBuf::from(primitive)).map_err(|e| value_error(format!("primitive {primitive:?}: {e}")))?;
        let trainer = crisp::trainer::Trainer::from_checkpoint(&dir).map_err(|e| value_error(format!("primitive {primitive:?}: {e}")))?;
        if trainer.config().task.name != task {
            return Err(value_error(format!("primitive {primitive:?} was trained on {}, the demos are {task}", trainer.config().task.name)));
        }
        let mut pip = trainer.config().pip.parser(crisp::method::Parsing::Pip);
        if let Some(v) = variant {
            pip.variant = v;
        }
        // The trainer's networks are not `Sync`, so this parse holds the GIL.
        trainer.parse(&demos.episodes, &pip).map_err(value_error)?
    };
    let out = PyList::empty(py);
    for p in &parsed {
        out.append(trace_dict(py, p, demos.goal_dim)?)?;
    }
    Ok(out)
}
