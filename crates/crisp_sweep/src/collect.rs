//! A sweep folder's results in three forms that today's report scripts and the workbench read:
//! `summary.csv` (a row per run), `curves.csv` (per task, variant, method and epoch of one
//! `metrics.csv` column: mean,
//! min, max and the IQM with its bootstrap band over seeds) and the `docs/results` tree
//! (`results/<task>-<variant>/<method>-seed<k>/`: `config.toml`, `metrics.csv`,
//! `wall_seconds`, `eval_<name>.json`, `result.json`).
//!
//! Only finished runs (`DONE`) count: a crashed or unfinished run's partial curve would
//! shorten its method's; `summary.csv` lists every run with its state.

use std::fmt::Write as _;
use std::path::Path;

use crate::stats::{BOOTSTRAP_RESAMPLES, iqm, iqm_band};
use crate::{Manifest, RunResult, RunState, SweepError, state};

/// What [`collect`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CollectSummary {
    pub runs: usize,
    pub done: usize,
    /// Rows of `curves.csv`.
    pub curve_rows: usize,
}

/// `(task, variant, method)`: the runs a curve averages over seeds.
type Group = (String, String, String);

/// One run's `(epoch, env_steps, value)` rows of a column.
type Rows = Vec<(usize, f64, f64)>;

/// One run's `metrics.csv`: the `(epoch, env_steps, value)` rows where `column` has a value.
pub(crate) fn read_column(path: &Path, column: &str) -> Result<Rows, SweepError> {
    let text = std::fs::read_to_string(path).map_err(|e| SweepError::io(path, &e))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let find = |name: &str| header.iter().position(|h| *h == name).ok_or_else(|| SweepError(format!("{}: no column {name:?} (columns: {})", path.display(), header.join(", "))));
    let (e_col, s_col, v_col) = (find("epoch")?, find("env_steps")?, find(column)?);
    let mut rows = Vec::new();
    for (n, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let bad = || SweepError(format!("{}: line {}: expected {} cells of numbers", path.display(), n + 2, header.len()));
        if cells.len() != header.len() {
            return Err(bad());
        }
        if cells[v_col].is_empty() {
            continue;
        }
        let epoch: usize = cells[e_col].parse().map_err(|_| bad())?;
        let steps: f64 = cells[s_col].parse().map_err(|_| bad())?;
        let value: f64 = cells[v_col].parse().map_err(|_| bad())?;
        if !value.is_finite() {
            return Err(SweepError(format!("{}: line {}: {column} is {value}", path.display(), n + 2)));
        }
        rows.push((epoch, steps, value));
    }
    Ok(rows)
}

fn cell<T: std::fmt::Display>(v: Option<T>) -> String {
    v.map_or_else(String::new, |v| v.to_string())
}

/// A finished run's folder in the `docs/results` layout: `config.toml`, `metrics.csv`,
/// `wall_seconds`, `eval_<name>.json` (as `crisp eval --json` prints) and `result.json`.
fn write_run(run: &Path, out: &Path, result: &RunResult) -> Result<(), SweepError> {
    for name in ["config.toml", "metrics.csv"] {
        let from = run.join(name);
        let text = std::fs::read_to_string(&from).map_err(|e| SweepError::io(&from, &e))?;
        write(&out.join(name), &text)?;
    }
    write(&out.join("wall_seconds"), &format!("{:.0}\n", result.wall_seconds))?;
    for e in &result.evals {
        let text = serde_json::to_string(&e.report).map_err(|x| SweepError(format!("{}: {x}", result.id)))?;
        write(&out.join(format!("eval_{}.json", e.name)), &format!("{text}\n"))?;
    }
    let text = serde_json::to_string_pretty(result).map_err(|x| SweepError(format!("{}: {x}", result.id)))?;
    write(&out.join(RunResult::FILE), &format!("{text}\n"))
}

/// Writes `text` to `path` (its folder made if missing; a temporary file, then renamed).
pub(crate) fn write(path: &Path, text: &str) -> Result<(), SweepError> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(|e| SweepError::io(parent, &e))?;
    }
    crisp_expert::write_atomically(path, text.as_bytes()).map_err(|e| SweepError::io(path, &e))
}

/// Collects sweep folder `dir`: writes `summary.csv`, `curves.csv` (of metrics column
/// `column`, `test_success` in the CLI) and the `results/` tree, seen from host `this_host`
/// (for which runs still run). With `publish`, each finished run's folder is also written
/// where the sweep's [`crate::Publish`] puts it.
pub fn collect(dir: &Path, column: &str, this_host: &str, publish: bool) -> Result<CollectSummary, SweepError> {
    let manifest = Manifest::load(dir)?;
    if publish && manifest.publish.is_none() {
        return Err(SweepError(format!("sweep {:?} has no `publish`: nowhere to publish to", manifest.sweep)));
    }
    let eval_names: Vec<String> = {
        let mut names: Vec<String> = Vec::new();
        for e in manifest.entries.iter().flat_map(|e| &e.evals) {
            if !names.contains(&e.name) {
                names.push(e.name.clone());
            }
        }
        names
    };
    let mut summary = String::from("id,task,variant,method,seed,state,epochs,env_steps,wall_seconds,final_test_success");
    for n in &eval_names {
        let _ = write!(summary, ",{n}_ever,{n}_final");
    }
    summary.push('\n');
    // (task, variant, method) -> per seed, the column's rows.
    let mut groups: Vec<(Group, Vec<Rows>)> = Vec::new();
    let mut done = 0;
    for entry in &manifest.entries {
        let run = entry.dir(dir);
        let st = state(&run, this_host);
        let result = if st == RunState::Done { Some(RunResult::load(&run)?) } else { None };
        let _ = write!(
            summary,
            "{},{},{},{},{},{},{},{},{},{}",
            entry.id,
            entry.task,
            entry.variant,
            entry.method,
            entry.seed,
            st.name(),
            entry.epochs,
            cell(result.as_ref().and_then(|r| r.env_steps)),
            cell(result.as_ref().map(|r| format!("{:.0}", r.wall_seconds))),
            cell(result.as_ref().and_then(|r| r.final_test_success))
        );
        for n in &eval_names {
            let e = result.as_ref().and_then(|r| r.evals.iter().find(|e| &e.name == n));
            let _ = write!(summary, ",{},{}", cell(e.map(|e| e.report.success_ever)), cell(e.map(|e| e.report.success_final)));
        }
        summary.push('\n');
        let Some(result) = result else { continue };
        done += 1;
        let key = (entry.task.clone(), entry.variant.clone(), entry.method.clone());
        let rows = read_column(&run.join("metrics.csv"), column)?;
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, seeds)) => seeds.push(rows),
            None => groups.push((key, vec![rows])),
        }
        // The docs/results tree, and where the sweep publishes.
        let tree = dir.join("results").join(format!("{}-{}", entry.task, entry.variant)).join(format!("{}-seed{}", entry.method, entry.seed));
        // An adopted run came from its published folder, which stays as committed.
        let published = if publish && !crate::markers::adopted(&run) { manifest.publish.as_ref().and_then(|p| entry.published(p)) } else { None };
        for out in std::iter::once(tree).chain(published) {
            write_run(&run, &out, &result)?;
        }
    }
    // The IQM band: the 95 % percentile bootstrap over seeds ([`BOOTSTRAP_RESAMPLES`]).
    let mut curves = String::from("task,variant,method,column,epoch,env_steps,seeds,mean,min,max,iqm,iqm_low,iqm_high\n");
    let mut curve_rows = 0;
    for ((task, variant, method), seeds) in &groups {
        let mut epochs: Vec<usize> = seeds.iter().flatten().map(|r| r.0).collect();
        epochs.sort_unstable();
        epochs.dedup();
        for epoch in epochs {
            let at: Vec<(f64, f64)> = seeds.iter().filter_map(|rows| rows.iter().find(|r| r.0 == epoch).map(|r| (r.1, r.2))).collect();
            let values: Vec<f64> = at.iter().map(|a| a.1).collect();
            let steps = at.iter().map(|a| a.0).sum::<f64>() / at.len() as f64;
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            let min = values.iter().copied().fold(f64::INFINITY, f64::min);
            let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let m = iqm(&values).unwrap_or(f64::NAN);
            let (lo, hi) = iqm_band(&values, BOOTSTRAP_RESAMPLES, epoch as u64).unwrap_or((f64::NAN, f64::NAN));
            let _ = writeln!(curves, "{task},{variant},{method},{column},{epoch},{steps:.0},{},{mean:.4},{min:.4},{max:.4},{m:.4},{lo:.4},{hi:.4}", values.len());
            curve_rows += 1;
        }
    }
    write(&dir.join("summary.csv"), &summary)?;
    write(&dir.join("curves.csv"), &curves)?;
    Ok(CollectSummary { runs: manifest.entries.len(), done, curve_rows })
}
