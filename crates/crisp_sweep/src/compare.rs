//! Curves of a results folder, grouped by method: what the workbench's *Compare* section draws.
//!
//! A results folder is any tree that holds run folders (`<method>-seed<k>/metrics.csv`): a
//! committed benchmark (`docs/results/maze/`, `docs/results/protocol/`) or a sweep folder
//! (`target/sweeps/NAME/runs/...`). The runs of one group are the seeds of one method in one
//! folder (`maze-easy-cpu/flat`); each group's curve is the mean over its seeds at each epoch
//! where every one of them has a value, with the band from the lowest to the highest seed.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::SweepError;
use crate::collect::read_column;

/// How deep below the root run folders are looked for (`protocol/maze-easy-cpu/flat-seed0` is 2;
/// a sweep's `runs/<task>/<variant>/<method>-seed<k>` is 4).
const MAX_DEPTH: usize = 5;

/// One run folder of a results tree.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunFolder {
    /// Its group: the folder it is in, relative to the root, and its method (`maze-easy-cpu/flat`).
    pub group: String,
    /// Its seed, from the folder's name (`flat-seed2`).
    pub seed: Option<u64>,
    /// The folder.
    pub path: PathBuf,
}

/// One point of a group's curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Band {
    /// The epoch.
    pub epoch: usize,
    /// The mean env steps of the seeds at that epoch.
    pub env_steps: f64,
    /// The mean over seeds.
    pub mean: f64,
    /// The lowest seed.
    pub low: f64,
    /// The highest seed.
    pub high: f64,
}

/// A group's curve.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupCurve {
    /// The group (`maze-easy-cpu/flat`).
    pub group: String,
    /// How many seeds it averages.
    pub seeds: usize,
    /// Its points, by epoch.
    pub bands: Vec<Band>,
}

impl GroupCurve {
    /// Its legend entry: the group and its seed count (`maze-easy-cpu/flat (3 seeds)`).
    pub fn label(&self) -> String {
        format!("{} ({} seed{})", self.group, self.seeds, if self.seeds == 1 { "" } else { "s" })
    }

    /// `[x, mean, low, high]` per epoch, x the epoch or (`by_steps`) the mean env steps there:
    /// what a plot of the group draws.
    pub fn points(&self, by_steps: bool) -> Vec<[f64; 4]> {
        self.bands.iter().map(|b| [if by_steps { b.env_steps } else { b.epoch as f64 }, b.mean, b.low, b.high]).collect()
    }
}

/// Every run folder under `root`, sorted by group and seed.
pub fn find_runs(root: &Path) -> Result<Vec<RunFolder>, SweepError> {
    if !root.is_dir() {
        return Err(SweepError(format!("{}: not a folder", root.display())));
    }
    let mut runs = Vec::new();
    let mut stack = vec![(root.to_path_buf(), 0)];
    while let Some((dir, depth)) = stack.pop() {
        if dir.join("metrics.csv").is_file() && dir != root {
            let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let (method, seed) = match name.rsplit_once("-seed") {
                Some((m, s)) if s.parse::<u64>().is_ok() => (m.to_owned(), s.parse().ok()),
                _ => (name.clone(), None),
            };
            let parent = dir.parent().and_then(|p| p.strip_prefix(root).ok()).map(|p| p.display().to_string()).unwrap_or_default();
            let group = if parent.is_empty() { method } else { format!("{parent}/{method}") };
            runs.push(RunFolder { group, seed, path: dir });
            continue;
        }
        if depth >= MAX_DEPTH {
            continue;
        }
        let entries = std::fs::read_dir(&dir).map_err(|e| SweepError::io(&dir, &e))?;
        for entry in entries.flatten() {
            let path = entry.path();
            // Checkpoints hold no metrics; skip them and hidden folders.
            let hidden = path.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.') || n == "checkpoints");
            if path.is_dir() && !hidden {
                stack.push((path, depth + 1));
            }
        }
    }
    runs.sort_by(|a, b| (&a.group, a.seed).cmp(&(&b.group, b.seed)));
    Ok(runs)
}

/// The columns of the first run's `metrics.csv`, `epoch` and `env_steps` left out.
pub fn columns(runs: &[RunFolder]) -> Result<Vec<String>, SweepError> {
    let Some(run) = runs.first() else { return Ok(vec![]) };
    let path = run.path.join("metrics.csv");
    let text = std::fs::read_to_string(&path).map_err(|e| SweepError::io(&path, &e))?;
    let header = text.lines().next().unwrap_or_default();
    Ok(header.split(',').filter(|c| !c.is_empty() && *c != "epoch" && *c != "env_steps").map(str::to_owned).collect())
}

/// Each group's curve of `column`.
pub fn curves(runs: &[RunFolder], column: &str) -> Result<Vec<GroupCurve>, SweepError> {
    let mut groups: BTreeMap<&str, Vec<&RunFolder>> = BTreeMap::new();
    for run in runs {
        groups.entry(&run.group).or_default().push(run);
    }
    let mut out = Vec::with_capacity(groups.len());
    for (group, members) in groups {
        let rows: Vec<_> = members.iter().map(|r| read_column(&r.path.join("metrics.csv"), column)).collect::<Result<_, _>>()?;
        let mut by_epoch: BTreeMap<usize, Vec<(f64, f64)>> = BTreeMap::new();
        for seed in &rows {
            for &(epoch, steps, value) in seed {
                by_epoch.entry(epoch).or_default().push((steps, value));
            }
        }
        let bands = by_epoch
            .into_iter()
            .filter(|(_, v)| v.len() == rows.len())
            .map(|(epoch, v)| {
                let n = v.len() as f64;
                let values = v.iter().map(|p| p.1);
                Band {
                    epoch,
                    env_steps: v.iter().map(|p| p.0).sum::<f64>() / n,
                    mean: values.clone().sum::<f64>() / n,
                    low: values.clone().fold(f64::INFINITY, f64::min),
                    high: values.fold(f64::NEG_INFINITY, f64::max),
                }
            })
            .collect();
        out.push(GroupCurve { group: group.to_owned(), seeds: rows.len(), bands });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_run(dir: &Path, rows: &[(usize, f64, Option<f64>)]) {
        use std::fmt::Write as _;
        std::fs::create_dir_all(dir).expect("dir");
        let mut text = String::from("epoch,env_steps,test_success\n");
        for (e, s, v) in rows {
            let _ = writeln!(text, "{e},{s},{}", v.map(|v| v.to_string()).unwrap_or_default());
        }
        std::fs::write(dir.join("metrics.csv"), text).expect("write");
    }

    #[test]
    fn runs_group_by_folder_and_method_and_curves_band_their_seeds() {
        let root = tempfile::tempdir().expect("tempdir");
        let r = root.path();
        write_run(&r.join("maze-cpu/flat-seed0"), &[(1, 10.0, None), (50, 500.0, Some(0.2)), (100, 1000.0, Some(0.4))]);
        write_run(&r.join("maze-cpu/flat-seed1"), &[(1, 12.0, None), (50, 520.0, Some(0.6)), (100, 1040.0, Some(0.8))]);
        write_run(&r.join("maze-cpu/bc-seed0"), &[(50, 400.0, Some(1.0))]);
        // A checkpoint folder with a stray metrics file is not a run.
        write_run(&r.join("maze-cpu/bc-seed0/checkpoints/epoch-000050"), &[(50, 400.0, Some(0.0))]);
        let runs = find_runs(r).expect("runs");
        let names: Vec<(String, Option<u64>)> = runs.iter().map(|x| (x.group.clone(), x.seed)).collect();
        assert_eq!(names, vec![("maze-cpu/bc".into(), Some(0)), ("maze-cpu/flat".into(), Some(0)), ("maze-cpu/flat".into(), Some(1))]);
        assert_eq!(columns(&runs).expect("columns"), vec!["test_success".to_owned()]);
        let curves = curves(&runs, "test_success").expect("curves");
        assert_eq!(curves.len(), 2);
        let flat = &curves[1];
        assert_eq!((flat.group.as_str(), flat.seeds), ("maze-cpu/flat", 2));
        assert_eq!(flat.bands.len(), 2, "epoch 1 has no value");
        let b = flat.bands[0];
        assert_eq!((b.epoch, b.env_steps), (50, 510.0));
        assert!((b.mean - 0.4).abs() < 1e-12 && (b.low - 0.2).abs() < 1e-12 && (b.high - 0.6).abs() < 1e-12, "{b:?}");
    }

    #[test]
    fn a_missing_folder_and_a_bad_column_are_named() {
        let e = find_runs(Path::new("/nonexistent/results")).expect_err("no folder");
        assert!(e.0.contains("/nonexistent/results"), "{e}");
        let root = tempfile::tempdir().expect("tempdir");
        write_run(&root.path().join("bc-seed0"), &[(1, 1.0, Some(0.5))]);
        let runs = find_runs(root.path()).expect("runs");
        assert_eq!(runs[0].group, "bc");
        let e = curves(&runs, "psi").expect_err("no such column");
        assert!(e.0.contains("no column \"psi\""), "{e}");
    }

    #[test]
    fn the_committed_protocol_benchmark_reads_as_groups() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/results/protocol");
        let runs = find_runs(&root).expect("runs");
        assert!(runs.iter().any(|r| r.group == "maze-easy-cpu/crisp-irl"), "{runs:?}");
        let curves = curves(&runs, "test_success").expect("curves");
        assert!(curves.iter().all(|c| !c.bands.is_empty()), "every group has points");
    }
}
