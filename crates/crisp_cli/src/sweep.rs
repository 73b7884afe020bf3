//! `crisp sweep`: plan, run, run locally, write a Slurm job array, show status, collect. The
//! grid, the manifest, the markers and the collection are `crisp_sweep`'s; this module trains
//! and evaluates one entry the way `crisp train` and `crisp eval` do.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use crisp_sweep::{Manifest, RunResult, RunState, markers};

use crate::interrupt::{self, Interrupt, Interrupted};
use crate::{Ended, TrainOptions, drive};

#[derive(Subcommand)]
pub enum SweepCommand {
    /// Resolve a sweep file into DIR/manifest.json: one entry per run (`task/variant/method-seedK`)
    /// with its resolved config and folder. Planning the same file again changes nothing; a
    /// folder planned from a different file is refused.
    Plan {
        /// The sweep file (`*.sweep.toml`).
        file: PathBuf,
        /// The sweep folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Run one entry: train (resuming from its checkpoint), evaluate its final checkpoint, and
    /// write `result.json` and `DONE` into its folder. On SIGTERM or SIGINT it finishes the
    /// epoch, writes a checkpoint and exits 143; run again, it goes on from there.
    Run {
        /// The sweep folder.
        dir: PathBuf,
        /// The entry (0-based; Slurm's `$SLURM_ARRAY_TASK_ID`).
        #[arg(long)]
        index: usize,
        /// Keep only the newest N checkpoints (default: the sweep file's `keep_last`).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
        keep_last: Option<u64>,
    },
    /// Run every entry not done yet on this machine, N at a time (each a `crisp sweep run`
    /// process, logging to DIR/logs/local_<index>.out). A signal stops them all with
    /// checkpoints.
    Local {
        /// The sweep folder.
        dir: PathBuf,
        /// Runs at once.
        #[arg(short = 'j', long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
        jobs: u64,
    },
    /// Write DIR/job.sbatch: a Slurm job array of `crisp sweep run DIR --index
    /// $SLURM_ARRAY_TASK_ID`, with `--requeue` and `--signal=B:TERM@120`, logs in
    /// DIR/logs/%A_%a.out.
    Slurm {
        /// The sweep folder.
        dir: PathBuf,
        /// The partition.
        #[arg(long)]
        partition: String,
        /// The time limit per run (HH:MM:SS, or D-HH:MM:SS).
        #[arg(long)]
        time: String,
        /// CPUs per run.
        #[arg(long, default_value_t = 1)]
        cpus: usize,
        /// At most K array tasks at once.
        #[arg(long, value_name = "K")]
        max_parallel: Option<usize>,
        /// Only the entries neither done nor running (missing or failed).
        #[arg(long)]
        only_missing: bool,
        /// Also submit it with `sbatch`.
        #[arg(long)]
        submit: bool,
    },
    /// How the runs stand: done, running, failed and missing.
    Status {
        /// The sweep folder.
        dir: PathBuf,
    },
    /// Write DIR/summary.csv, DIR/curves.csv (mean, min, max and IQM with a bootstrap band over
    /// seeds, per epoch) and the docs/results tree DIR/results/<task>-<variant>/<method>-seed<k>/
    /// from the finished runs.
    Collect {
        /// The sweep folder.
        dir: PathBuf,
        /// The metrics.csv column of curves.csv.
        #[arg(long, default_value = "test_success")]
        column: String,
        /// Also write each finished run where the sweep file's `publish` says (a docs/results
        /// folder, relative to the current folder).
        #[arg(long)]
        publish: bool,
    },
    /// Take the runs committed where the sweep publishes (same config, every evaluation there)
    /// into DIR as finished runs, so that `local` or `slurm --only-missing` runs only the rest.
    Adopt {
        /// The sweep folder.
        dir: PathBuf,
    },
    /// Plan a sweep file and compare each run's config with the config.toml committed where
    /// its `publish` says: the same, which fields differ, or not committed. Exits 1 when any
    /// differs.
    Check {
        /// The sweep file.
        file: PathBuf,
    },
}

pub fn run(command: SweepCommand) -> Result<()> {
    match command {
        SweepCommand::Plan { file, out } => plan(&file, &out),
        SweepCommand::Run { dir, index, keep_last } => run_entry(&dir, index, keep_last.map(|n| usize::try_from(n).unwrap_or(usize::MAX))),
        SweepCommand::Local { dir, jobs } => local(&dir, usize::try_from(jobs).unwrap_or(usize::MAX)),
        SweepCommand::Slurm { dir, partition, time, cpus, max_parallel, only_missing, submit } => {
            slurm(&dir, &crisp_sweep::slurm::SlurmJob { partition, time, cpus, max_parallel }, only_missing, submit)
        }
        SweepCommand::Status { dir } => status(&dir),
        SweepCommand::Collect { dir, column, publish } => collect(&dir, &column, publish),
        SweepCommand::Check { file } => check(&file),
        SweepCommand::Adopt { dir } => adopt(&dir),
    }
}

/// This machine's name, as the `RUNNING` markers and `result.json` give it.
fn host() -> String {
    gethostname::gethostname().to_string_lossy().into_owned()
}

/// A sweep file's text and its manifest.
fn read_plan(file: &Path) -> Result<(String, Manifest)> {
    let text = std::fs::read_to_string(file).with_context(|| format!("{}", file.display()))?;
    let source = file.display().to_string();
    let manifest = crisp_sweep::plan(&crisp_sweep::SweepFile::parse(&text, &source)?, &source)?;
    Ok((text, manifest))
}

fn plan(file: &Path, out: &Path) -> Result<()> {
    let (text, manifest) = read_plan(file)?;
    match crisp_sweep::write_plan(&manifest, &text, out)? {
        crisp_sweep::PlanOutcome::Written => out!("planned {} runs of sweep {} into {}", manifest.entries.len(), manifest.sweep, out.join(crisp_sweep::MANIFEST).display()),
        crisp_sweep::PlanOutcome::UpToDate => out!("{} already holds this plan ({} runs): nothing changed", out.display(), manifest.entries.len()),
    }
    Ok(())
}

/// Removes the `RUNNING` marker when an attempt ends, however it returns.
struct Running<'a>(&'a Path);

impl Drop for Running<'_> {
    fn drop(&mut self) {
        if let Err(e) = markers::remove(self.0, markers::RUNNING) {
            tracing::warn!(path = %self.0.display(), "cannot remove the RUNNING marker: {e}");
        }
    }
}

/// Seconds earlier attempts of a run spent, kept in its folder between attempts.
const WALL_SO_FAR: &str = ".wall_seconds";

/// How one attempt at an entry ended, short of an error.
enum Attempt {
    Done(Vec<crisp_sweep::NamedEval>),
    Interrupted(usize),
}

fn run_entry(dir: &Path, index: usize, keep_last: Option<usize>) -> Result<()> {
    let manifest = Manifest::load(dir)?;
    let entry = manifest.entry(index)?;
    let run = entry.dir(dir);
    let host = host();
    if crisp_sweep::state(&run, &host) == RunState::Done {
        out!("{} is done already", entry.id);
        return Ok(());
    }
    let _lock = crisp::checkpoint::RunLock::acquire(&run)?;
    for stale in crisp::checkpoint::remove_temporaries(&run)? {
        tracing::info!(path = %stale.display(), "removed what a killed run left");
    }
    markers::remove(&run, markers::FAILED).with_context(|| format!("{}", run.display()))?;
    markers::write(&run, markers::RUNNING, &format!("{host} {}\n", std::process::id())).with_context(|| format!("{}", run.display()))?;
    let running = Running(&run);
    let before: f64 = std::fs::read_to_string(run.join(WALL_SO_FAR)).ok().and_then(|t| t.trim().parse().ok()).unwrap_or(0.0);
    let t0 = Instant::now();
    let interrupt = Interrupt::install()?;
    let attempt = attempt(&manifest, entry, &run, keep_last, &interrupt);
    let wall = before + t0.elapsed().as_secs_f64();
    let mut result = RunResult {
        wall_seconds: wall,
        crisp_version: env!("CARGO_PKG_VERSION").to_owned(),
        git_commit: env!("CRISP_GIT_COMMIT").to_owned(),
        host,
        command_line: std::env::args().collect(),
        ended_unix: std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()),
        ..RunResult::of(entry)
    };
    if let Ok(text) = std::fs::read_to_string(run.join("metrics.csv")) {
        (result.env_steps, result.final_test_success) = crisp_sweep::last_row(&text);
    }
    match attempt {
        Ok(Attempt::Interrupted(epoch)) => {
            crisp_expert::write_atomically(&run.join(WALL_SO_FAR), format!("{wall}\n").as_bytes()).with_context(|| format!("{}", run.display()))?;
            drop(running);
            Err(Interrupted { epoch: Some(epoch), resume: format!("crisp sweep run {} --index {index}", dir.display()) }.into())
        }
        Ok(Attempt::Done(evals)) => {
            result.evals = evals;
            result.save(&run)?;
            markers::write(&run, markers::DONE, &format!("{}\n", result.ended_unix)).with_context(|| format!("{}", run.display()))?;
            drop(running);
            let shown: Vec<String> = result.evals.iter().map(|e| format!("{} ever {:.3} final {:.3}", e.name, e.report.success_ever, e.report.success_final)).collect();
            out!("{}: done in {wall:.0} s; {}", entry.id, shown.join("; "));
            Ok(())
        }
        Err(e) => {
            let why = format!("{e:#}");
            result.exit_status = 1;
            result.error = Some(why.clone());
            // The failure is what matters; a result that cannot be written is logged under it.
            if let Err(w) = result.save(&run) {
                tracing::warn!("{w}");
            }
            markers::write(&run, markers::FAILED, &format!("{why}\n")).with_context(|| format!("{}", run.display()))?;
            drop(running);
            Err(e.context(format!("{} failed", entry.id)))
        }
    }
}

/// Trains the entry to its last epoch (resuming where a checkpoint is) and evaluates it.
fn attempt(manifest: &Manifest, entry: &crisp_sweep::Entry, run: &Path, keep_last: Option<usize>, interrupt: &Interrupt) -> Result<Attempt> {
    let config = entry.train_config()?;
    let resume = crisp::checkpoint::holds_run(run);
    let trainer = if resume {
        let checkpoint = crisp::checkpoint::resolve(run)?;
        out!("{}: resuming from {}", entry.id, checkpoint.display());
        crisp::trainer::Trainer::from_checkpoint_with(&checkpoint, config.clone())?
    } else {
        crisp::trainer::Trainer::new(config.clone())?
    };
    crisp_expert::write_atomically(&run.join("config.toml"), config.to_toml()?.as_bytes()).with_context(|| format!("{}", run.display()))?;
    if !trainer.finished() {
        let options =
            TrainOptions { checkpoint_every: manifest.checkpoint_every, resume, recording: true, keep_last: Some(keep_last.unwrap_or(manifest.keep_last)), profile: false };
        if let Ended::Interrupted { epoch } = drive(trainer, &config, &options, run, interrupt)? {
            return Ok(Attempt::Interrupted(epoch));
        }
    }
    let checkpoint = crisp::checkpoint::resolve(run)?;
    let mut trainer = crisp::trainer::Trainer::from_checkpoint(&checkpoint)?;
    let mut evals = Vec::new();
    for e in &entry.evals {
        if interrupt.raised() {
            return Ok(Attempt::Interrupted(trainer.epoch()));
        }
        let range = e.instances[0]..e.instances[1];
        let evaluation = trainer.evaluate(range.clone(), e.episodes, None).with_context(|| format!("evaluation {:?}", e.name))?;
        let c = trainer.config();
        evals.push(crisp_sweep::NamedEval {
            name: e.name.clone(),
            report: crisp_sweep::EvalReport {
                checkpoint: checkpoint.display().to_string(),
                task: c.task.name.to_string(),
                method: c.method.to_string(),
                seed: c.seed,
                epoch: trainer.epoch(),
                instances: e.instances,
                split: crisp_sweep::split_name(&range),
                episodes: e.episodes,
                success_rule: evaluation.rule,
                success: evaluation.success(),
                success_ever: evaluation.success_ever,
                success_final: evaluation.success_final,
                nonstationarity: evaluation.nonstationarity,
                redraw_goals: None,
                low_level: "learned".into(),
            },
        });
    }
    Ok(Attempt::Done(evals))
}

fn local(dir: &Path, jobs: usize) -> Result<()> {
    use std::os::unix::process::CommandExt as _;
    let manifest = Manifest::load(dir)?;
    let host = host();
    let todo: Vec<usize> =
        manifest.entries.iter().filter(|e| !matches!(crisp_sweep::state(&e.dir(dir), &host), RunState::Done | RunState::Running { .. })).map(|e| e.index).collect();
    let total = manifest.entries.len();
    out!("sweep {}: {} of {total} runs to do, {jobs} at a time", manifest.sweep, todo.len());
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("{}", logs.display()))?;
    let exe = std::env::current_exe().context("cannot find this crisp binary")?;
    let interrupt = Interrupt::install()?;
    let mut queue = todo.into_iter();
    let mut running: Vec<(usize, std::process::Child)> = Vec::new();
    let (mut done, mut failed, mut stopped, mut forwarded) = (0, Vec::new(), 0, false);
    loop {
        while running.len() < jobs && !interrupt.raised() {
            let Some(i) = queue.next() else { break };
            let log_path = logs.join(format!("local_{i}.out"));
            let log = std::fs::File::create(&log_path).with_context(|| format!("{}", log_path.display()))?;
            let child = std::process::Command::new(&exe)
                .args(["sweep", "run"])
                .arg(dir)
                .args(["--index", &i.to_string()])
                .stdin(std::process::Stdio::null())
                .stdout(log.try_clone()?)
                .stderr(log)
                // Its own process group: a Ctrl-C reaches this process only, which passes one
                // SIGTERM on (a second signal would end a run without its checkpoint).
                .process_group(0)
                .spawn()
                .with_context(|| format!("cannot start {}", exe.display()))?;
            running.push((i, child));
        }
        if running.is_empty() {
            break;
        }
        if interrupt.raised() && !forwarded {
            for (_, child) in &running {
                let _ = rustix::process::kill_process(rustix::process::Pid::from_child(child), rustix::process::Signal::TERM);
            }
            forwarded = true;
        }
        std::thread::sleep(Duration::from_millis(100));
        let mut k = 0;
        while k < running.len() {
            let Some(status) = running[k].1.try_wait()? else {
                k += 1;
                continue;
            };
            let (i, _) = running.swap_remove(k);
            let id = &manifest.entries[i].id;
            match status.code() {
                Some(0) => {
                    done += 1;
                    out!("{id}: done ({done} this time)");
                }
                Some(c) if c == i32::from(interrupt::EXIT_CODE) => {
                    stopped += 1;
                    out!("{id}: stopped with a checkpoint");
                }
                _ => {
                    out!("{id}: FAILED ({status}); see {}", logs.join(format!("local_{i}.out")).display());
                    failed.push(id.clone());
                }
            }
        }
    }
    if forwarded || interrupt.raised() {
        return Err(Interrupted { epoch: None, resume: format!("crisp sweep local {} -j {jobs}", dir.display()) })
            .with_context(|| format!("{done} runs done, {stopped} stopped with checkpoints, {} failed", failed.len()));
    }
    if !failed.is_empty() {
        bail!("{} of the runs failed: {}", failed.len(), failed.join(", "));
    }
    out!("sweep {}: {done} runs done; `crisp sweep collect {}` gathers them", manifest.sweep, dir.display());
    Ok(())
}

fn slurm(dir: &Path, job: &crisp_sweep::slurm::SlurmJob, only_missing: bool, submit: bool) -> Result<()> {
    let manifest = Manifest::load(dir)?;
    let host = host();
    let indices: Vec<usize> = manifest
        .entries
        .iter()
        .filter(|e| !only_missing || matches!(crisp_sweep::state(&e.dir(dir), &host), RunState::Missing { .. } | RunState::Failed(_)))
        .map(|e| e.index)
        .collect();
    let abs = std::fs::canonicalize(dir).with_context(|| format!("{}", dir.display()))?;
    let exe = std::env::current_exe().and_then(std::fs::canonicalize).context("cannot find this crisp binary")?;
    let text = crisp_sweep::slurm::script(&manifest.sweep, &abs, &exe, &indices, job)?;
    let logs = abs.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("{}", logs.display()))?;
    let path = abs.join("job.sbatch");
    crisp_expert::write_atomically(&path, text.as_bytes()).with_context(|| format!("{}", path.display()))?;
    out!("wrote {}: {} array tasks ({})", path.display(), indices.len(), crisp_sweep::slurm::array_spec(&indices));
    if submit {
        let o = std::process::Command::new("sbatch").arg(&path).output().context("cannot run sbatch (is Slurm installed here?)")?;
        if !o.status.success() {
            bail!("sbatch {}: {}", path.display(), String::from_utf8_lossy(&o.stderr).trim());
        }
        out!("{}", String::from_utf8_lossy(&o.stdout).trim());
    }
    Ok(())
}

fn status(dir: &Path) -> Result<()> {
    let manifest = Manifest::load(dir)?;
    let host = host();
    let states: Vec<RunState> = manifest.entries.iter().map(|e| crisp_sweep::state(&e.dir(dir), &host)).collect();
    let count = |name: &str| states.iter().filter(|s| s.name() == name).count();
    out!("sweep {}: {} runs: {} done, {} running, {} failed, {} missing", manifest.sweep, states.len(), count("done"), count("running"), count("failed"), count("missing"));
    for (e, s) in manifest.entries.iter().zip(&states) {
        match s {
            RunState::Done => {}
            RunState::Running { host, pid } => out!("  running  {:>4} {} (process {pid} on {host})", e.index, e.id),
            RunState::Failed(why) => out!("  failed   {:>4} {}: {why}", e.index, e.id),
            RunState::Missing { resumable } => out!("  missing  {:>4} {}{}", e.index, e.id, if *resumable { " (resumes from its checkpoint)" } else { "" }),
        }
    }
    Ok(())
}

fn check(file: &Path) -> Result<()> {
    let (_, manifest) = read_plan(file)?;
    let source = file.display().to_string();
    let checks = crisp_sweep::check(&manifest, Path::new("."))?;
    let (mut same, mut differ, mut missing) = (0, 0, 0);
    for (id, c) in &checks {
        match c {
            crisp_sweep::Check::Same => same += 1,
            crisp_sweep::Check::NotCommitted => {
                missing += 1;
                out!("  not committed  {id}");
            }
            crisp_sweep::Check::Differs(fields) => {
                differ += 1;
                let shown: Vec<String> = fields.iter().map(|(f, old, new)| format!("{f}: {old} committed, {new} planned")).collect();
                out!("  differs        {id}: {}", shown.join("; "));
            }
        }
    }
    out!("{source}: {} runs: {same} the same as committed, {differ} differ, {missing} not committed", checks.len());
    if differ > 0 {
        bail!("{differ} planned configs differ from the committed ones");
    }
    Ok(())
}

fn adopt(dir: &Path) -> Result<()> {
    let adopted = crisp_sweep::adopt(dir, &host())?;
    let count = |want: &crisp_sweep::Adopted| adopted.iter().filter(|(_, a)| a == want).count();
    for (id, a) in &adopted {
        if let crisp_sweep::Adopted::Skipped(why) = a {
            out!("  not adopted  {id}: {why}");
        }
    }
    out!(
        "{}: {} runs adopted from their committed folders, {} done already, {} not adopted",
        dir.display(),
        count(&crisp_sweep::Adopted::Adopted),
        count(&crisp_sweep::Adopted::AlreadyDone),
        adopted.iter().filter(|(_, a)| matches!(a, crisp_sweep::Adopted::Skipped(_))).count()
    );
    Ok(())
}

fn collect(dir: &Path, column: &str, publish: bool) -> Result<()> {
    let s = crisp_sweep::collect(dir, column, &host(), publish)?;
    out!(
        "collected {} of {} runs (only finished runs count): {}, {} ({} rows of {column}), {}",
        s.done,
        s.runs,
        dir.join("summary.csv").display(),
        dir.join("curves.csv").display(),
        s.curve_rows,
        dir.join("results").display()
    );
    Ok(())
}
