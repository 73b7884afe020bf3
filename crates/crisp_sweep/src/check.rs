//! Does a sweep file reproduce its committed runs? [`check`] compares every planned config with
//! the `config.toml` committed in the run's [`crate::Publish`] folder, field by field.

use crisp::config::TrainConfig;

use crate::{Manifest, SweepError};

/// How one planned run compares with its committed folder.
#[derive(Clone, Debug, PartialEq)]
pub enum Check {
    /// The committed `config.toml` reads as the planned config.
    Same,
    /// These dotted fields differ: `(field, committed, planned)`.
    Differs(Vec<(String, String, String)>),
    /// No committed `config.toml` for it.
    NotCommitted,
}

/// The fields where two TOML values differ, as dotted paths with both values.
fn diff(path: &str, a: &toml::Value, b: &toml::Value, out: &mut Vec<(String, String, String)>) {
    match (a, b) {
        (toml::Value::Table(ta), toml::Value::Table(tb)) => {
            let mut keys: Vec<&String> = ta.keys().chain(tb.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                match (ta.get(k), tb.get(k)) {
                    (Some(x), Some(y)) => diff(&p, x, y, out),
                    (x, y) => out.push((p, x.map_or("(none)".into(), ToString::to_string), y.map_or("(none)".into(), ToString::to_string))),
                }
            }
        }
        _ if a != b => out.push((path.to_owned(), a.to_string(), b.to_string())),
        _ => {}
    }
}

/// Each entry of `manifest` against its committed folder (none where the sweep publishes
/// nothing); the publish paths are relative to `root` (the repository).
pub fn check(manifest: &Manifest, root: &std::path::Path) -> Result<Vec<(String, Check)>, SweepError> {
    let Some(publish) = &manifest.publish else {
        return Err(SweepError(format!("sweep {:?} has no `publish`: nothing committed to compare with", manifest.sweep)));
    };
    let mut out = Vec::new();
    for e in &manifest.entries {
        let committed = e.published(publish).map(|f| root.join(f).join("config.toml")).filter(|p| p.is_file());
        let Some(path) = committed else {
            out.push((e.id.clone(), Check::NotCommitted));
            continue;
        };
        let old = TrainConfig::from_file(&path, &TrainConfig::default()).map_err(|x| SweepError(x.to_string()))?;
        let new = e.train_config()?;
        if old == new {
            out.push((e.id.clone(), Check::Same));
            continue;
        }
        let enc = |c: &TrainConfig| toml::Value::try_from(c).map_err(|x| SweepError(format!("{}: {x}", e.id)));
        let mut fields = Vec::new();
        diff("", &enc(&old)?, &enc(&new)?, &mut fields);
        out.push((e.id.clone(), Check::Differs(fields)));
    }
    Ok(out)
}

/// What [`adopt`] did with one entry.
#[derive(Clone, Debug, PartialEq)]
pub enum Adopted {
    /// Its committed run became the sweep's finished run.
    Adopted,
    /// Done in the sweep already.
    AlreadyDone,
    /// Not adopted, and why (not committed, another config, an evaluation missing).
    Skipped(String),
}

/// Takes the runs committed where the sweep publishes into sweep folder `dir` as finished runs,
/// so that a benchmark whose folders are partly committed goes on with the rest: an entry is
/// adopted when its committed `config.toml` reads as the planned config and an
/// `eval_<name>.json` of the same instances and episodes is there for each of its evaluations.
/// Its folder gets `config.toml`, `metrics.csv`, a `result.json` built from those files (its
/// `git_commit` says where it was adopted from) and `DONE`; no checkpoint.
pub fn adopt(dir: &std::path::Path, this_host: &str) -> Result<Vec<(String, Adopted)>, SweepError> {
    let manifest = Manifest::load(dir)?;
    let checks = check(&manifest, std::path::Path::new("."))?;
    let publish = manifest.publish.as_ref().ok_or_else(|| SweepError::new("no publish"))?;
    let mut out = Vec::new();
    for (entry, (_, c)) in manifest.entries.iter().zip(checks) {
        let run = entry.dir(dir);
        if crate::state(&run, this_host) == crate::RunState::Done {
            out.push((entry.id.clone(), Adopted::AlreadyDone));
            continue;
        }
        let skip = |why: String| (entry.id.clone(), Adopted::Skipped(why));
        match c {
            Check::Same => {}
            Check::NotCommitted => {
                out.push(skip("not committed".into()));
                continue;
            }
            Check::Differs(fields) => {
                out.push(skip(format!("its committed config differs in {}", fields.iter().map(|f| f.0.as_str()).collect::<Vec<_>>().join(", "))));
                continue;
            }
        }
        let from = entry.published(publish).ok_or_else(|| SweepError::new("no published folder"))?;
        let mut evals = Vec::new();
        for e in &entry.evals {
            let path = from.join(format!("eval_{}.json", e.name));
            let report: Option<crate::EvalReport> = std::fs::read_to_string(&path).ok().and_then(|t| serde_json::from_str(&t).ok());
            match report {
                Some(r) if r.instances == e.instances && r.episodes == e.episodes => evals.push(crate::NamedEval { name: e.name.clone(), report: r }),
                _ => break,
            }
        }
        if evals.len() != entry.evals.len() {
            out.push(skip(format!(
                "{} lacks an evaluation of the sweep's ({})",
                from.display(),
                entry.evals.iter().map(|e| format!("eval_{}.json", e.name)).collect::<Vec<_>>().join(", ")
            )));
            continue;
        }
        let read = |name: &str| {
            let p = from.join(name);
            std::fs::read_to_string(&p).map_err(|e| SweepError(format!("{}: {e}", p.display())))
        };
        let (config, metrics) = (read("config.toml")?, read("metrics.csv")?);
        let wall = read("wall_seconds").ok().and_then(|t| t.trim().parse::<f64>().ok()).unwrap_or(0.0);
        let (env_steps, final_test_success) = last_row(&metrics);
        crate::collect::write(&run.join("config.toml"), &config)?;
        crate::collect::write(&run.join("metrics.csv"), &metrics)?;
        let result = crate::RunResult {
            env_steps,
            final_test_success,
            evals,
            wall_seconds: wall,
            git_commit: format!("unknown: adopted from {}", from.display()),
            ..crate::RunResult::of(entry)
        };
        result.save(&run)?;
        crate::markers::write(&run, crate::markers::DONE, crate::markers::ADOPTED).map_err(|e| SweepError(format!("{}: {e}", run.display())))?;
        out.push((entry.id.clone(), Adopted::Adopted));
    }
    Ok(out)
}

/// The last row's env steps of a `metrics.csv` text, and its last evaluated test success.
pub fn last_row(metrics: &str) -> (Option<u64>, Option<f32>) {
    let mut lines = metrics.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let (Some(steps), Some(test)) = (header.iter().position(|h| *h == "env_steps"), header.iter().position(|h| *h == "test_success")) else {
        return (None, None);
    };
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let last = rows.last().and_then(|r| r.get(steps)).and_then(|v| v.parse().ok());
    let success = rows.iter().rev().find_map(|r| r.get(test).filter(|v| !v.is_empty()).and_then(|v| v.parse().ok()));
    (last, success)
}
