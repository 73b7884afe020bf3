//! A sweep as a Slurm job array: one array task per manifest entry, each running
//! `crisp sweep run DIR --index $SLURM_ARRAY_TASK_ID`.
//!
//! The script asks for `--requeue` and `--signal=B:TERM@120`: two minutes before the time
//! limit (or on preemption) the batch step gets SIGTERM, and `crisp sweep run` (which the
//! script `exec`s, so it is the step's own process) finishes its epoch, writes a checkpoint and
//! exits 143; run again (requeued, or `--only-missing`), it resumes there.

use std::fmt::Write as _;
use std::path::Path;

use crate::SweepError;

/// What the job asks of Slurm.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SlurmJob {
    /// `--partition`.
    pub partition: String,
    /// `--time`: `MM`, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM` or `D-HH:MM:SS`.
    pub time: String,
    /// `--cpus-per-task`.
    pub cpus: usize,
    /// At most this many array tasks at once (`%K`).
    pub max_parallel: Option<usize>,
}

/// Slurm's accepted forms of a time limit (`sbatch --time`).
fn valid_time(t: &str) -> bool {
    let digits = |s: &str| !s.is_empty() && s.len() <= 4 && s.chars().all(|c| c.is_ascii_digit());
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    if days.is_some_and(|d| !digits(d)) {
        return false;
    }
    let parts: Vec<&str> = rest.split(':').collect();
    (1..=3).contains(&parts.len()) && parts.iter().all(|p| digits(p))
}

/// Array indices as Slurm writes them: runs of consecutive indices as `A-B`, joined by commas.
pub fn array_spec(indices: &[usize]) -> String {
    let mut out = String::new();
    let mut i = 0;
    while i < indices.len() {
        let start = indices[i];
        let mut end = start;
        while i + 1 < indices.len() && indices[i + 1] == end + 1 {
            i += 1;
            end = indices[i];
        }
        if !out.is_empty() {
            out.push(',');
        }
        if end == start {
            let _ = write!(out, "{start}");
        } else {
            let _ = write!(out, "{start}-{end}");
        }
        i += 1;
    }
    out
}

/// The text of `job.sbatch` for array tasks `indices` of the sweep `name` in folder `dir`
/// (absolute), run by the `crisp` binary at `crisp` (absolute).
pub fn script(name: &str, dir: &Path, crisp: &Path, indices: &[usize], job: &SlurmJob) -> Result<String, SweepError> {
    if indices.is_empty() {
        return Err(SweepError::new("no runs to submit: every run is done or running"));
    }
    let plain = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | ','));
    if !plain(&job.partition) {
        return Err(SweepError(format!("--partition {:?}: expected a partition name (letters, digits, '_', '-', '.', ',')", job.partition)));
    }
    if !valid_time(&job.time) {
        return Err(SweepError(format!("--time {:?}: expected HH:MM:SS (or MM, MM:SS, D-HH, D-HH:MM, D-HH:MM:SS)", job.time)));
    }
    if job.cpus == 0 {
        return Err(SweepError::new("--cpus: must be at least 1"));
    }
    if job.max_parallel == Some(0) {
        return Err(SweepError::new("--max-parallel: must be at least 1"));
    }
    let quote = |p: &Path| -> Result<String, SweepError> {
        let s = p.to_str().ok_or_else(|| SweepError(format!("{}: not UTF-8", p.display())))?;
        if s.contains(['\'', '\n']) {
            return Err(SweepError(format!("{s:?}: a path with a quote or a newline cannot go into the job script")));
        }
        Ok(format!("'{s}'"))
    };
    let (dir_q, crisp_q) = (quote(dir)?, quote(crisp)?);
    let logs = dir.join("logs");
    let logs_s = logs.to_str().ok_or_else(|| SweepError(format!("{}: not UTF-8", logs.display())))?;
    if logs_s.contains(char::is_whitespace) || logs_s.contains(['\'', '"']) {
        return Err(SweepError(format!("{logs_s:?}: Slurm's --output takes no spaces or quotes; plan the sweep into a plainer path")));
    }
    let mut array = array_spec(indices);
    if let Some(k) = job.max_parallel {
        let _ = write!(array, "%{k}");
    }
    let mut s = String::new();
    let _ = writeln!(s, "#!/bin/bash");
    let _ = writeln!(s, "# Written by `crisp sweep slurm`: sweep {name}, {} runs.", indices.len());
    let _ = writeln!(s, "#SBATCH --job-name=crisp-{name}");
    let _ = writeln!(s, "#SBATCH --array={array}");
    let _ = writeln!(s, "#SBATCH --partition={}", job.partition);
    let _ = writeln!(s, "#SBATCH --time={}", job.time);
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", job.cpus);
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    let _ = writeln!(s, "#SBATCH --requeue");
    let _ = writeln!(s, "#SBATCH --signal=B:TERM@120");
    let _ = writeln!(s, "#SBATCH --output={logs_s}/%A_%a.out");
    // A requeued task adds to its log instead of replacing it.
    let _ = writeln!(s, "#SBATCH --open-mode=append");
    let _ = writeln!(s, "set -euo pipefail");
    let _ = writeln!(s, "exec {crisp_q} sweep run {dir_q} --index \"$SLURM_ARRAY_TASK_ID\"");
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job() -> SlurmJob {
        SlurmJob { partition: "cpu".into(), time: "04:00:00".into(), cpus: 2, max_parallel: Some(8) }
    }

    #[test]
    fn array_specs_join_runs_of_indices() {
        assert_eq!(array_spec(&[0, 1, 2, 3]), "0-3");
        assert_eq!(array_spec(&[0, 2, 3, 4, 7, 9, 10]), "0,2-4,7,9-10");
        assert_eq!(array_spec(&[5]), "5");
    }

    #[test]
    fn the_script_asks_for_the_array_requeue_and_the_signal_and_runs_one_entry() {
        let s = script("grid", Path::new("/data/sweep"), Path::new("/opt/crisp"), &[0, 1, 2, 5], &job()).expect("valid");
        for line in [
            "#SBATCH --array=0-2,5%8",
            "#SBATCH --requeue",
            "#SBATCH --signal=B:TERM@120",
            "#SBATCH --output=/data/sweep/logs/%A_%a.out",
            "#SBATCH --partition=cpu",
            "#SBATCH --time=04:00:00",
            "#SBATCH --cpus-per-task=2",
            "exec '/opt/crisp' sweep run '/data/sweep' --index \"$SLURM_ARRAY_TASK_ID\"",
        ] {
            assert!(s.lines().any(|l| l == line), "missing {line:?} in\n{s}");
        }
    }

    #[test]
    fn bad_job_settings_are_refused_by_name() {
        let bad = |j: SlurmJob, needle: &str| {
            let e = script("grid", Path::new("/d"), Path::new("/c"), &[0], &j).expect_err("refused");
            assert!(e.0.contains(needle), "{e}");
        };
        bad(SlurmJob { time: "4h".into(), ..job() }, "--time");
        bad(SlurmJob { time: "1-".into(), ..job() }, "--time");
        bad(SlurmJob { partition: "cpu\n#SBATCH --x".into(), ..job() }, "--partition");
        bad(SlurmJob { cpus: 0, ..job() }, "--cpus");
        bad(SlurmJob { max_parallel: Some(0), ..job() }, "--max-parallel");
        assert!(script("grid", Path::new("/d"), Path::new("/c"), &[], &job()).is_err());
        for t in ["30", "30:00", "4:00:00", "1-00", "1-4:00", "2-04:00:00"] {
            assert!(valid_time(t), "{t}");
        }
    }
}
