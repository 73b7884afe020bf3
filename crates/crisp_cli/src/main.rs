//! `crisp`: the command line face of CRISP Workbench.
//!
//! A thin layer over the library crates: it parses arguments, shows progress, and turns every
//! error into one line on stderr and a non-zero exit code.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use crisp_env::TaskKind;
use crisp_expert::DemoSet;
use indicatif::{ProgressBar, ProgressStyle};

/// `println!` that ends the program quietly when stdout is closed (`crisp parse ... | head`)
/// instead of panicking on the broken pipe.
macro_rules! out {
    ($($arg:tt)*) => { $crate::emit(format_args!($($arg)*)) };
}

fn emit(line: std::fmt::Arguments) {
    use std::io::Write as _;
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = writeln!(stdout, "{line}")
        && e.kind() == std::io::ErrorKind::BrokenPipe
    {
        std::process::exit(0);
    }
}

// After `out!`, which they use.
mod interrupt;
mod sweep;

#[derive(Parser)]
#[command(name = "crisp", version, about = "CRISP Workbench: demos, parsing and training for hierarchical RL")]
struct Cli {
    /// More log output (repeat for more).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Generate expert demonstrations and write them to an .npz demo file.
    Demos {
        /// The task (maze, pick, bin, hollow, rope, kitchen; maze-easy, pick-easy, bin-easy, hollow-easy).
        #[arg(long)]
        task: TaskKind,
        /// How many successful demos to keep.
        #[arg(long, default_value_t = 100)]
        count: usize,
        /// The generator's seed: the same seed gives the same file, byte for byte.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// How many training instances the demos cycle over (demo k is on training instance
        /// k mod N: 0..100, then 300..400, ...; never a test or validation layout). The paper's
        /// 100 by default; train with the same `train_instances` to use more.
        #[arg(long, default_value_t = crisp_expert::DEFAULT_INSTANCES)]
        instances: usize,
        /// Where to write the demo file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Train a method on a task. --out gets the resolved config (config.toml), per-epoch
    /// metrics (metrics.csv), checkpoints (checkpoints/epoch-N, latest) and a rerun recording
    /// (recording.rrd).
    Train {
        /// The task (maze, pick, bin, hollow, rope, kitchen; maze-easy, pick-easy, bin-easy, hollow-easy); without the flag, the --config
        /// file's, else maze.
        #[arg(long)]
        task: Option<TaskKind>,
        /// crisp-irl, crisp-bc, crisp-rpl, rpl, hier, hier-neg, hac, saga, raps (maze only), flat,
        /// dac or bc; without the flag, the --config file's, else crisp-irl.
        #[arg(long)]
        method: Option<crisp::config::Method>,
        /// Seed of the run; without the flag, the --config file's, else 0.
        #[arg(long)]
        seed: Option<u64>,
        /// Where the learners train: cpu or wgpu (a build with the `wgpu` cargo feature); without the flag, the --config file's, else cpu. With
        /// --resume it moves the run to that device.
        #[arg(long)]
        device: Option<crisp::config::Compute>,
        /// A TOML file with any `TrainConfig` fields, laid over the task's preset (a resolved
        /// config.toml of a run is read as written); task, method and seed flags given override
        /// it, flags not given never do.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Start from the paper's table (3x512 networks, batch 1024) instead of the CPU preset.
        #[arg(long)]
        paper: bool,
        /// Presets laid over the base, in order, before the --config file: cpu (ours), paper (as
        /// --paper), authors (the authors' scoring and training choices: success at the last
        /// step, the low level running all c steps, the BC term summed, the discriminator on
        /// replay states, no exploration noise, the 9-value table-top observation; networks and
        /// batch stay the base's). Repeatable: `--paper --preset authors`.
        #[arg(long, value_name = "NAME")]
        preset: Vec<crisp::config::Preset>,
        /// Number of epochs (one training episode each).
        #[arg(long)]
        epochs: Option<usize>,
        /// Epochs between checkpoints (0: only at the end).
        #[arg(long, default_value_t = 100)]
        checkpoint_every: usize,
        /// Go on from the latest checkpoint in --out (with --epochs: up to that many in all).
        /// Without it, an --out that already holds a run is refused.
        #[arg(long)]
        resume: bool,
        /// Keep only the newest N checkpoints in --out (default: all).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
        keep_last: Option<u64>,
        /// Do not write recording.rrd.
        #[arg(long)]
        no_recording: bool,
        /// Also write profile.csv: each epoch's seconds in PIP, the rollout, each level's
        /// updates and the evaluation.
        #[arg(long)]
        profile: bool,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Evaluate a checkpoint (deterministic actions) on a range of instances and report its
    /// success under both rules: at any step (ever) and at the episode's last step (final).
    Eval {
        /// A checkpoint directory, or a run directory (its latest checkpoint).
        #[arg(long)]
        checkpoint: PathBuf,
        /// The instances: train (0..100, the training instances and the demos', where the
        /// authors' code scores), test (100..200), val (200..300), or a range `A..B` (end
        /// excluded).
        #[arg(long, alias = "layouts", default_value = "test")]
        instances: String,
        /// Episodes (default: one per layout).
        #[arg(long)]
        episodes: Option<usize>,
        /// Redraw each episode's goal (episode i: goal seed SEED + i), keeping the instance's
        /// maze: e.g. `--layouts 0..100 --redraw-goals 0` asks whether an agent generalizes to
        /// new goals in the training mazes or learned their fixed goals (maze only).
        #[arg(long, value_name = "SEED")]
        redraw_goals: Option<u64>,
        /// Print one JSON object (`success_ever`, `success_final`, ...) instead of text.
        #[arg(long)]
        json: bool,
        /// Score the run's high level over the task's hand-made primitive instead of its own
        /// learned low level (the fidelity ladder's S4c; hierarchies only).
        #[arg(long)]
        hand_made_low: bool,
    },
    /// Run PIP alone with a checkpoint's primitive over a demo file and summarize its trace.
    Parse {
        /// The demo file.
        #[arg(long)]
        demos: PathBuf,
        /// A checkpoint directory, or a run directory (its latest checkpoint).
        #[arg(long, required_unless_present = "hand_made", conflicts_with = "hand_made")]
        checkpoint: Option<PathBuf>,
        /// Parse with the task's hand-made primitive (the scripted expert pursuing the subgoal;
        /// the maze's straight line) and the task's default PIP settings, instead of a
        /// checkpoint's learned primitive. The task is the demo file's.
        #[arg(long)]
        hand_made: bool,
        /// paper, authors or window:K (default: the run's own).
        #[arg(long)]
        variant: Option<crisp::pip::PipVariant>,
        /// Print every attempt of every demo.
        #[arg(long)]
        attempts: bool,
        /// Also write the traces as a rerun recording.
        #[arg(long)]
        rrd: Option<PathBuf>,
        /// Also write one demo's parse as an animated GIF (the PIP stepper's playback: a frame
        /// per attempt).
        #[arg(long)]
        gif: Option<PathBuf>,
        /// The demo the GIF shows.
        #[arg(long, default_value_t = 0, requires = "gif")]
        gif_demo: usize,
    },
    /// Write a checkpoint's primitive (the low-level policy and its normalizers) as one
    /// .safetensors policy file, which the workbench's PIP stepper opens (also on the web).
    ExportPrimitive {
        /// A checkpoint directory, or a run directory (its latest checkpoint).
        #[arg(long)]
        checkpoint: PathBuf,
        /// The policy file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Export a run folder (`crisp train`'s: its config.toml and history.jsonl) as an MCAP file
    /// (JSON channels with schemas, Foxglove scene channels, the config as metadata) or a rerun
    /// recording.
    Export {
        /// The run folder.
        run: PathBuf,
        /// Write MCAP.
        #[arg(long, conflicts_with = "rrd", required_unless_present = "rrd")]
        mcap: bool,
        /// Write a rerun .rrd recording.
        #[arg(long)]
        rrd: bool,
        /// The file to write (default: RUN/run.mcap or RUN/run.rrd).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Draw a figure for a paper: of a run folder (`crisp train`'s), its test success curve, its
    /// curriculum's subgoal-step histograms per phase, or a curriculum scene with the numbered
    /// subgoals of one evaluation episode; of a results folder (`docs/results/<name>/`, a sweep
    /// folder), every method's mean and seed band for a column of metrics.csv (`compare`). SVG,
    /// PDF or PNG by --out's extension; light unless --dark.
    Figure {
        /// The run folder (its config.toml and history.jsonl), or for `compare` a results folder.
        run: PathBuf,
        /// Which panel: success, histograms, scene or compare.
        #[arg(long, default_value = "success")]
        panel: String,
        /// --panel compare: the metrics.csv column.
        #[arg(long, default_value = "test_success")]
        column: String,
        /// --panel compare: against env steps instead of epochs.
        #[arg(long)]
        steps: bool,
        /// The file to write: .svg, .pdf or .png.
        #[arg(long)]
        out: PathBuf,
        /// Width x height in pixels (the PDF page at 96 per inch).
        #[arg(long, default_value = "800x500")]
        size: String,
        /// The workbench's dark theme instead of the light one.
        #[arg(long)]
        dark: bool,
        /// --panel scene: the curriculum snapshot (default: the last).
        #[arg(long)]
        snapshot: Option<usize>,
        /// --panel scene: the evaluation episode of the snapshot.
        #[arg(long, default_value_t = 0)]
        episode: usize,
    },
    /// Measure SAC update throughput (updates/s) at the paper's and the CPU preset's shapes,
    /// each beside its roofline (the update's GEMM FLOPs against this machine's sustained GEMM
    /// rate at its main shape), and write the results to --out (JSON).
    Bench {
        /// Updates timed per learner and shape.
        #[arg(long, default_value_t = 50)]
        updates: usize,
        /// Where the learners train: cpu or wgpu (a build with the `wgpu` cargo feature). On a
        /// GPU the learners' thread pools hold only the host's side, so only one thread each is
        /// measured.
        #[arg(long, default_value = "cpu")]
        device: crisp::config::Compute,
        /// Where to write the results.
        #[arg(long, default_value = "docs/results/sac_throughput.json")]
        out: PathBuf,
    },
    /// Measure env steps/s of tasks with uniformly random actions on one thread (episodes reset
    /// at their horizon), and write the results to --out (JSON).
    BenchEnv {
        /// The tasks (all when none is given).
        #[arg(long = "task")]
        tasks: Vec<TaskKind>,
        /// Seconds of stepping per task.
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// Where to write the results.
        #[arg(long, default_value = "docs/results/env_steps.json")]
        out: PathBuf,
    },
    /// Describe a demo file and replay each demo to check it reaches its goal.
    Inspect {
        /// The demo file.
        file: PathBuf,
        /// Print one line per episode.
        #[arg(long)]
        episodes: bool,
    },
    /// Sweeps: a grid of runs from a `*.sweep.toml` file, planned into a folder, run here or as
    /// a Slurm job array, resumable, and collected into tables and curves.
    Sweep {
        #[command(subcommand)]
        command: sweep::SweepCommand,
    },
    /// The oracle hierarchy of the fidelity ladder (S4a): the bundled demos' PIP subgoals as the
    /// high level, the task's hand-made primitive as the low level, on each demo's training
    /// instance; success at any step and at the last, with the low level stopping on reach and
    /// running all `c` steps.
    Oracle {
        /// Tasks (repeatable; default: maze, pick, bin, hollow, kitchen).
        #[arg(long)]
        task: Vec<TaskKind>,
        /// S4b: the same subgoals pursued by this run's (or checkpoint's) learned primitive
        /// instead of the hand-made one; its task is the one scored.
        #[arg(long, conflicts_with = "task")]
        checkpoint: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version go to stdout with exit 0; a usage error is one line on stderr.
            if !e.use_stderr() {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            // clap's message may span lines before its usage block: fold them into one.
            let text = e.render().to_string();
            let message: Vec<&str> = text.lines().take_while(|l| !l.trim().is_empty() && !l.starts_with("Usage:")).map(str::trim).collect();
            eprintln!("{} (see `crisp --help`)", message.join(" "));
            return ExitCode::from(2);
        }
    };
    let level = match cli.verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    tracing_subscriber::fmt().with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| level.into())).with_writer(std::io::stderr).init();
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<interrupt::Interrupted>().is_some() => {
            eprintln!("{e:#}");
            ExitCode::from(interrupt::EXIT_CODE)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(command: Command) -> Result<()> {
    match command {
        Command::Demos { task, count, seed, instances, out } => demos(task, count, seed, instances, &out),
        Command::Inspect { file, episodes } => inspect(&file, episodes),
        Command::Oracle { task, checkpoint } => oracle(&task, checkpoint.as_deref()),
        Command::Bench { updates, device, out } => bench(updates, device, &out),
        Command::BenchEnv { tasks, seconds, out } => bench_env(&tasks, seconds, &out),
        Command::Train { task, method, seed, device, config, paper, preset, epochs, checkpoint_every, resume, keep_last, no_recording, profile, out } => {
            let options = TrainOptions { checkpoint_every, resume, recording: !no_recording, keep_last: keep_last.map(|n| usize::try_from(n).unwrap_or(usize::MAX)), profile };
            let base = Base { paper, presets: preset };
            train(task, method, seed, device, config.as_deref(), &base, epochs, &options, &out)
        }
        Command::Eval { checkpoint, instances, episodes, redraw_goals, json, hand_made_low } => eval(&checkpoint, &instances, episodes, redraw_goals, json, hand_made_low),
        Command::Parse { demos, checkpoint, hand_made: _, variant, attempts, rrd, gif, gif_demo } => {
            parse(&demos, checkpoint.as_deref(), variant, attempts, rrd.as_deref(), gif.as_deref().map(|g| (g, gif_demo)))
        }
        Command::ExportPrimitive { checkpoint, out } => export_primitive(&checkpoint, &out),
        Command::Export { run, mcap, rrd: _, out } => export(&run, mcap, out),
        Command::Figure { run, panel, column, steps, out, size, dark, snapshot, episode } => {
            let size = figure_size(&size)?;
            let theme = if dark { crisp_record::figure::Theme::Dark } else { crisp_record::figure::Theme::Light };
            let figure = if panel == "compare" { compare_figure(&run, &column, steps)? } else { run_figure(&run, &panel, snapshot, episode)? };
            write_figure(&figure, &out, size, theme)
        }
        Command::Sweep { command } => sweep::run(command),
    }
}

fn bar(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} {msg} ({elapsed})").unwrap_or_else(|_| ProgressStyle::default_bar()).progress_chars("=> "));
    bar.set_prefix(what.to_owned());
    bar
}

fn demos(task: TaskKind, count: usize, seed: u64, instances: usize, out: &std::path::Path) -> Result<()> {
    if count == 0 {
        bail!("--count must be at least 1");
    }
    if instances == 0 {
        bail!("--instances must be at least 1");
    }
    // A file that cannot be written is reported before the demos are generated, not after.
    let dir = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        bail!("--out {}: the folder {} does not exist", out.display(), dir.display());
    }
    if out.is_dir() {
        bail!("--out {}: is a folder; give the demo file's path", out.display());
    }
    tracing::info!(%task, count, seed, instances, out = %out.display(), "generating demos");
    let progress = bar(count as u64, "demos");
    let generated = crisp_expert::generate_over(task, count, seed, instances, &|_attempts, kept| {
        progress.set_position(kept as u64);
    });
    progress.finish_and_clear();
    let kept = generated.demos.episodes.len();
    let attempts = kept + generated.failures.len();
    out!("{kept} of {attempts} attempts reached the goal; {} failed", generated.failures.len());
    for (k, layout, why) in &generated.failures {
        out!("  attempt {k} (layout {layout}): {why}");
    }
    if kept < count {
        bail!("only {kept} of the {count} requested demos succeeded; nothing written");
    }
    generated.demos.save(out)?;
    out!("wrote {} demos to {}", kept, out.display());
    Ok(())
}

fn inspect(file: &std::path::Path, per_episode: bool) -> Result<()> {
    // Read once without a task to learn which task it is, then check against that task.
    let demos = DemoSet::load(file, None)?;
    let task: TaskKind = demos.task.parse().with_context(|| format!("{}", file.display()))?;
    let mut env = task.make();
    let demos = DemoSet::load(file, Some(env.spec()))?;
    let lengths: Vec<usize> = demos.episodes.iter().map(crisp_expert::Episode::len).collect();
    let total: usize = lengths.iter().sum();
    out!("file        {}", file.display());
    out!("task        {} (generator {}, seed {})", demos.task, demos.generator, demos.generator_seed);
    out!("episodes    {}", demos.episodes.len());
    out!(
        "lengths     min {} / mean {:.1} / max {} ({} transitions)",
        lengths.iter().min().unwrap_or(&0),
        total as f64 / lengths.len().max(1) as f64,
        lengths.iter().max().unwrap_or(&0),
        total
    );
    out!("dims        observation {} / goal {} / action {}", demos.obs_dim, demos.goal_dim, demos.action_dim);
    let spec = env.spec();
    for line in crisp_expert::LengthReport::of(&demos, spec.max_episode_steps, spec.low_level_horizon).lines() {
        out!("{line}");
    }
    let progress = bar(demos.episodes.len() as u64, "replay");
    let mut ok = 0;
    let mut worst_error = 0.0f32;
    let mut lines = Vec::new();
    for (i, episode) in demos.episodes.iter().enumerate() {
        let r = crisp_expert::replay(env.as_mut(), episode).with_context(|| format!("{}: episode {i}", file.display()))?;
        ok += usize::from(r.success);
        worst_error = worst_error.max(r.max_state_error);
        lines.push(format!(
            "  {i:>4}  layout {:>3}  length {:>3}  {}  final distance {:.4} m  max state error {:.2e}",
            episode.layout,
            episode.len(),
            if r.success { "success" } else { "FAILED " },
            r.final_distance,
            r.max_state_error
        ));
        progress.inc(1);
    }
    progress.finish_and_clear();
    if per_episode {
        for l in &lines {
            out!("{l}");
        }
    }
    out!("replay      {ok}/{} reach the goal; max state error {worst_error:.2e}", demos.episodes.len());
    Ok(())
}

/// How `crisp train` runs.
struct TrainOptions {
    checkpoint_every: usize,
    resume: bool,
    recording: bool,
    keep_last: Option<usize>,
    profile: bool,
}

/// `metrics.csv`, `history.jsonl` and (with `--profile`) `profile.csv` of a run directory,
/// written on the run's thread before each checkpoint ([`crisp::run::EpochLog`]).
struct RunLogs {
    csv: std::io::BufWriter<std::fs::File>,
    history: std::io::BufWriter<std::fs::File>,
    profile: Option<std::io::BufWriter<std::fs::File>>,
}

impl crisp::run::EpochLog for RunLogs {
    fn log(&mut self, report: &crisp::trainer::EpochReport) -> std::io::Result<()> {
        writeln!(self.csv, "{}", report.metrics.csv_row())?;
        if let Some(p) = self.profile.as_mut() {
            writeln!(p, "{}", report.profile.csv_row(report.metrics.epoch))?;
        }
        writeln!(self.history, "{}", crisp::history::HistoryLine::of(report))?;
        // Each epoch reaches the file as it ends (`tail -f metrics.csv`); durability waits
        // for `sync`, before each checkpoint.
        for f in [Some(&mut self.csv), Some(&mut self.history), self.profile.as_mut()].into_iter().flatten() {
            f.flush()?;
        }
        Ok(())
    }

    fn sync(&mut self) -> std::io::Result<()> {
        for f in [Some(&mut self.csv), Some(&mut self.history), self.profile.as_mut()].into_iter().flatten() {
            f.flush()?;
            f.get_ref().sync_all()?;
        }
        Ok(())
    }
}

/// Opens a per-epoch log for appending. Resuming keeps the header (if any) and the first
/// `epochs` rows, which belong to the checkpoint; a fresh run starts the file anew.
fn open_log(path: &Path, resume: bool, epochs: usize, header: Option<&str>) -> Result<std::io::BufWriter<std::fs::File>> {
    let name = || path.display().to_string();
    if resume && path.is_file() {
        let text = std::fs::read_to_string(path).with_context(name)?;
        let kept: Vec<&str> = text.lines().take(epochs + usize::from(header.is_some())).collect();
        let body = if kept.is_empty() { String::new() } else { format!("{}\n", kept.join("\n")) };
        crisp_expert::write_atomically(path, body.as_bytes()).with_context(name)?;
        return Ok(std::io::BufWriter::new(std::fs::OpenOptions::new().append(true).open(path).with_context(name)?));
    }
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).with_context(name)?);
    if let Some(h) = header {
        writeln!(f, "{h}")?;
    }
    Ok(f)
}

/// What a run's config starts from: the CPU or the paper's table, then the presets in order.
struct Base {
    paper: bool,
    presets: Vec<crisp::config::Preset>,
}

impl Base {
    /// The base config of `task`.
    fn of(&self, task: TaskKind) -> crisp::config::TrainConfig {
        let table = if self.paper { crisp::config::TrainConfig::paper() } else { crisp::config::TrainConfig::default() }.with_task(task);
        self.presets.iter().fold(table, |c, &p| c.with_preset(p))
    }
}

#[allow(clippy::too_many_arguments)]
fn train(
    task: Option<TaskKind>,
    method: Option<crisp::config::Method>,
    seed: Option<u64>,
    device: Option<crisp::config::Compute>,
    config_file: Option<&std::path::Path>,
    base: &Base,
    epochs: Option<usize>,
    options: &TrainOptions,
    out: &std::path::Path,
) -> Result<()> {
    // One writer per run directory; the lock goes when this function returns.
    let _lock = crisp::checkpoint::RunLock::acquire(out)?;
    for stale in crisp::checkpoint::remove_temporaries(out)? {
        tracing::info!(path = %stale.display(), "removed what a killed run left");
    }
    let (trainer, config) = if options.resume {
        if config_file.is_some() || base.paper || !base.presets.is_empty() {
            bail!("--resume takes the run's own config; drop --config/--paper/--preset");
        }
        let dir = crisp::checkpoint::resolve(out)?;
        let mut config = crisp::checkpoint::read_config(&dir)?;
        if let Some(e) = epochs {
            config.budget.epochs = e;
        }
        if let Some(d) = device {
            config.device = d;
        }
        if task.is_some_and(|t| t != config.task.name) || method.is_some_and(|m| m != config.method) || seed.is_some_and(|s| s != config.seed) {
            bail!("{} holds a {} run of {} with seed {}; --task/--method/--seed disagree", out.display(), config.method, config.task.name, config.seed);
        }
        let trainer = crisp::trainer::Trainer::from_checkpoint_with(&dir, config.clone())?;
        if trainer.finished() {
            out!("{} is at epoch {} of {}: nothing to train (raise --epochs to go on)", out.display(), trainer.epoch(), config.budget.epochs);
            return Ok(());
        }
        out!("resuming {} at epoch {} from {}", config.method, trainer.epoch(), dir.display());
        (trainer, config)
    } else {
        if crisp::checkpoint::holds_run(out) {
            bail!("{} already holds a run (checkpoints/latest): add --resume to go on with it, or choose another --out", out.display());
        }
        let preset_for = |t: TaskKind| base.of(t);
        let first_task = task.unwrap_or(TaskKind::Maze);
        let mut config = match config_file {
            Some(path) => {
                let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
                let read = |base: &crisp::config::TrainConfig| crisp::config::TrainConfig::from_toml(&text, base).map_err(|e| e.in_file(path));
                let first = read(&preset_for(first_task))?;
                // A file that names its task is laid over that task's preset.
                if task.is_none() && first.task.name != first_task { read(&preset_for(first.task.name))? } else { first }
            }
            None => preset_for(first_task),
        };
        if let Some(t) = task {
            config.task.name = t;
        }
        if let Some(m) = method {
            config.method = m;
        }
        if let Some(s) = seed {
            config.seed = s;
        }
        if let Some(d) = device {
            config.device = d;
        }
        if let Some(e) = epochs {
            config.budget.epochs = e;
        }
        // Trainer::new validates the config (both paths build one).
        (crisp::trainer::Trainer::new(config.clone())?, config)
    };
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let resolved = config.to_toml()?;
    crisp_expert::write_atomically(&out.join("config.toml"), resolved.as_bytes()).with_context(|| format!("{}", out.display()))?;
    tracing::info!("resolved config:\n{resolved}");

    let interrupt = interrupt::Interrupt::install()?;
    let (task, method, seed) = (config.task.name, config.method, config.seed);
    match drive(trainer, &config, options, out, &interrupt)? {
        Ended::Finished { last_success } => {
            out!(
                "{} on {} (seed {seed}): {} epochs, final test success {}; wrote {}",
                method,
                task,
                config.budget.epochs,
                last_success.map_or("-".into(), |s| format!("{s:.2}")),
                out.display()
            );
            Ok(())
        }
        Ended::Interrupted { epoch } => Err(interrupt::Interrupted { epoch: Some(epoch), resume: format!("crisp train --resume --out {}", out.display()) }.into()),
    }
}

/// A run's rerun recording (`recording.rrd`).
#[cfg(feature = "rrd")]
type Recorder = crisp_record::RunRecorder;

/// A build without rerun (`--no-default-features`) records nothing.
#[cfg(not(feature = "rrd"))]
struct Recorder;

#[cfg(not(feature = "rrd"))]
#[allow(clippy::unnecessary_wraps)] // the same signature as the rerun build's
fn open_recorder(path: &Path, _name: &str, _task: TaskKind, _demos: Vec<crisp_expert::Episode>) -> Result<Option<Recorder>> {
    tracing::warn!("this crisp was built without rerun (--no-default-features): no {}", path.display());
    Ok(None)
}

#[cfg(not(feature = "rrd"))]
impl Recorder {
    fn log_epoch(&mut self, _report: &crisp::trainer::EpochReport) -> Result<()> {
        Ok(())
    }

    fn finish(self) -> Result<()> {
        Ok(())
    }
}

/// Starts a run's recording at `path`.
#[cfg(feature = "rrd")]
fn open_recorder(path: &Path, name: &str, task: TaskKind, demos: Vec<crisp_expert::Episode>) -> Result<Option<Recorder>> {
    Ok(Some(crisp_record::RunRecorder::create(path, name, task, demos)?))
}

/// How [`drive`] ended.
enum Ended {
    /// Every epoch ran; the last evaluated test success.
    Finished { last_success: Option<f32> },
    /// A signal stopped it after epoch `epoch`, with a checkpoint there.
    Interrupted { epoch: usize },
}

/// Trains `trainer` to its last epoch into run folder `out` (whose lock the caller holds):
/// `metrics.csv`, `history.jsonl`, `profile.csv`, checkpoints and the recording, with a
/// progress bar. On SIGTERM or SIGINT ([`interrupt::Interrupt`]) the run finishes its epoch,
/// writes a checkpoint and stops.
fn drive(trainer: crisp::trainer::Trainer, config: &crisp::config::TrainConfig, options: &TrainOptions, out: &Path, interrupt: &interrupt::Interrupt) -> Result<Ended> {
    let (task, method, seed) = (config.task.name, config.method, config.seed);
    let start_epoch = trainer.epoch();
    // metrics.csv (a header and a row per epoch) and history.jsonl (a line per epoch, with the
    // curriculum snapshots the workbench shows). On resume both are cut back to the checkpoint.
    let csv = open_log(&out.join("metrics.csv"), options.resume, start_epoch, Some(crisp::trainer::EpochMetrics::CSV_HEADER))?;
    let history = open_log(&out.join("history.jsonl"), options.resume, start_epoch, None)?;
    // A resumed run profiles from where it goes on (profile.csv keeps the rows it has).
    let profile = if options.profile { Some(open_log(&out.join("profile.csv"), options.resume, start_epoch, Some(crisp::trainer::EpochProfile::CSV_HEADER))?) } else { None };
    let mut recorder = if options.recording {
        let path = out.join(if start_epoch > 0 { format!("recording-from-{start_epoch}.rrd") } else { "recording.rrd".into() });
        open_recorder(&path, &format!("{method} seed {seed}"), trainer.config().task.name, trainer.demos().to_vec())?
    } else {
        None
    };
    let run_options = crisp::run::RunOptions {
        out_dir: Some(out.to_path_buf()),
        checkpoint_every: options.checkpoint_every,
        keep_last: options.keep_last,
        log: Some(Box::new(RunLogs { csv, history, profile })),
        ..Default::default()
    };
    let mut handle = crisp::run::TrainerHandle::spawn(&format!("{method}-{seed}"), trainer, run_options)?;
    let progress = bar(config.budget.epochs as u64, method.name());
    progress.set_position(start_epoch as u64);
    let mut last_success = None;
    let mut failure = None;
    let (mut asked_to_stop, mut stopped_at) = (false, None);
    loop {
        if !asked_to_stop && interrupt.raised() {
            // The epoch under way ends, and the run stops with a checkpoint of it (a stop
            // checkpoints into `out_dir`).
            handle.stop();
            asked_to_stop = true;
        }
        let Some(event) = handle.next_event(std::time::Duration::from_millis(200)) else {
            if handle.ended() {
                break;
            }
            continue;
        };
        match event {
            crisp::run::Event::Epoch(report) => {
                let m = &report.metrics;
                if let Some(r) = recorder.as_mut() {
                    r.log_epoch(&report)?;
                }
                if let Some(s) = m.test_success {
                    last_success = Some(s);
                }
                progress.set_message(format!("test success {}", last_success.map_or("-".into(), |s| format!("{s:.2}"))));
                progress.inc(1);
            }
            crisp::run::Event::Checkpointed(dir) => tracing::info!(dir = %dir.display(), "checkpoint written"),
            crisp::run::Event::Failed(why) => failure = Some(why),
            crisp::run::Event::Stopped { epochs } => stopped_at = Some(epochs),
            crisp::run::Event::Finished { .. } | crisp::run::Event::Paused | crisp::run::Event::Resumed | crisp::run::Event::Primitive(_) | crisp::run::Event::Started { .. } => {}
        }
        if handle.ended() {
            break;
        }
    }
    if let Some(r) = recorder.take() {
        r.finish()?;
    }
    progress.finish_and_clear();
    let ended = handle.ended();
    handle.join();
    if !ended && failure.is_none() {
        failure = Some("the training thread ended without reporting why".into());
    }
    if let Some(why) = failure {
        bail!("{method} on {task} (seed {seed}) failed: {why}");
    }
    Ok(match stopped_at {
        Some(epoch) => Ended::Interrupted { epoch },
        None => Ended::Finished { last_success },
    })
}

/// `train`, `test`, `val` (or `validation`) or `A..B` as a range of instances.
fn instance_range(text: &str) -> Result<std::ops::Range<u64>> {
    crisp_sweep::parse_instances(text).map_err(|e| anyhow::anyhow!("--{e}"))
}

/// The most episodes `crisp eval` runs without an explicit `--episodes` (one per instance).
const MAX_DEFAULT_EPISODES: u64 = 100_000;

fn eval(checkpoint: &std::path::Path, instances: &str, episodes: Option<usize>, redraw_goals: Option<u64>, json: bool, hand_made_low: bool) -> Result<()> {
    let range = instance_range(instances)?;
    let dir = crisp::checkpoint::resolve(checkpoint)?;
    let mut trainer = crisp::trainer::Trainer::from_checkpoint(&dir)?;
    let low_level = if hand_made_low { format!("hand-made: {}", trainer.use_hand_made_low_level()?) } else { "learned".to_owned() };
    let span = range.end - range.start;
    if episodes.is_none() && span > MAX_DEFAULT_EPISODES {
        bail!("--instances {instances}: {span} instances, one episode each, is more than {MAX_DEFAULT_EPISODES}; give --episodes");
    }
    let n = episodes.unwrap_or(span as usize);
    if n == 0 {
        bail!("--episodes must be at least 1");
    }
    let evaluation = trainer.evaluate(range.clone(), n, redraw_goals)?;
    let split = crisp_sweep::split_name(&range);
    let config = trainer.config();
    if json {
        let report = crisp_sweep::EvalReport {
            checkpoint: dir.display().to_string(),
            task: config.task.name.to_string(),
            method: config.method.to_string(),
            seed: config.seed,
            epoch: trainer.epoch(),
            instances: [range.start, range.end],
            split,
            episodes: n,
            success_rule: evaluation.rule,
            success: evaluation.success(),
            success_ever: evaluation.success_ever,
            success_final: evaluation.success_final,
            nonstationarity: evaluation.nonstationarity,
            redraw_goals,
            low_level,
        };
        out!("{}", serde_json::to_string(&report)?);
        return Ok(());
    }
    out!("checkpoint  {} ({} at epoch {})", dir.display(), config.method, trainer.epoch());
    out!("low level   {low_level}");
    out!("instances   {}..{} ({split} split), {n} episodes, deterministic actions, each run to T", range.start, range.end);
    if let Some(g) = redraw_goals {
        out!("goals       redrawn (goal seeds {g}..{}), the instances' own goals replaced", g.wrapping_add(n as u64));
    }
    out!("success     {:.3} (the run's rule, {})", evaluation.success(), evaluation.rule.name());
    out!("ever        {:.3} (the goal reached at any step)", evaluation.success_ever);
    out!("final       {:.3} (the goal held at the last step)", evaluation.success_final);
    if let Some(d) = evaluation.nonstationarity {
        out!("non-stationarity distance  {d:.4} (mean distance from each subgoal to where the primitive got)");
    }
    Ok(())
}

fn export_primitive(checkpoint: &Path, out: &Path) -> Result<()> {
    let (dir, primitive) = crisp::primitive::TrainedPrimitive::from_checkpoint(checkpoint)?;
    primitive.save(out)?;
    out!("wrote {} ({} from {})", out.display(), primitive.label, dir.display());
    Ok(())
}

/// `crisp export`: a run folder's config and history as MCAP or `.rrd`.
fn export(run: &Path, mcap: bool, out: Option<PathBuf>) -> Result<()> {
    let config = crisp::checkpoint::read_config(run)?;
    let path = run.join("history.jsonl");
    let text = std::fs::read_to_string(&path).with_context(|| format!("{}", path.display()))?;
    let history = crisp::history::RunHistory::from_jsonl(&path.display().to_string(), &text).map_err(anyhow::Error::msg)?;
    let out = out.unwrap_or_else(|| run.join(if mcap { "run.mcap" } else { "run.rrd" }));
    if mcap {
        crisp_record::mcap_export::write_run(&out, &config, &history)?;
    } else {
        #[cfg(feature = "rrd")]
        {
            let task = config.task.name;
            let spec = task.make().spec().clone();
            let demos = if let Some(p) = &config.task.demos {
                DemoSet::load(p, Some(&spec))?
            } else {
                let (name, bytes) = crisp::bundled_demos(task);
                DemoSet::from_npz_bytes(name, bytes, Some(&spec))?
            };
            let name = run.file_name().map_or_else(|| "run".to_owned(), |n| n.to_string_lossy().into_owned());
            crisp_record::record_history(&out, &name, task, &history, &demos.episodes, None)?;
        }
        #[cfg(not(feature = "rrd"))]
        bail!("--rrd: this crisp was built without rerun (--no-default-features); build it with the default features");
    }
    out!("wrote {} ({} epochs, {} curriculum snapshots)", out.display(), history.metrics.len(), history.snapshots.len());
    Ok(())
}

/// `crisp figure --size`: `WIDTHxHEIGHT` in pixels.
fn figure_size(size: &str) -> Result<crisp_record::figure::Size> {
    let (w, h) = size.split_once(['x', 'X']).with_context(|| format!("--size {size}: expected WIDTHxHEIGHT, e.g. 800x500"))?;
    let parse = |v: &str| v.trim().parse::<u32>().with_context(|| format!("--size {size}: {v:?} is not a whole number of pixels"));
    Ok(crisp_record::figure::Size { width: parse(w)?, height: parse(h)? })
}

/// `crisp figure` of a run folder: `success`, `histograms` or `scene`.
fn run_figure(run: &Path, panel: &str, snapshot: Option<usize>, episode: usize) -> Result<crisp_record::figure::Figure> {
    let config = crisp::checkpoint::read_config(run)?;
    let path = run.join("history.jsonl");
    let text = std::fs::read_to_string(&path).with_context(|| format!("{} (for a results folder use --panel compare)", path.display()))?;
    let history = crisp::history::RunHistory::from_jsonl(&path.display().to_string(), &text).map_err(anyhow::Error::msg)?;
    let name = run.file_name().map_or_else(|| "run".to_owned(), |n| n.to_string_lossy().into_owned());
    let task = config.task.name;
    let epochs = config.budget.epochs.max(history.metrics.last().map_or(0, |m| m.epoch));
    Ok(match panel {
        "success" => crisp_record::figure::success_curves(&format!("{} · {} · test success", task.name(), config.method), &[(name, &history)])?,
        "histograms" => crisp_record::figure::curriculum_histograms(&name, &history, epochs, task)?,
        "scene" => {
            let last = history.snapshots.len().checked_sub(1).with_context(|| format!("{}: no curriculum snapshots", path.display()))?;
            crisp_record::figure::curriculum_scene(&name, &history, snapshot.unwrap_or(last), episode, task)?
        }
        other => bail!("--panel {other}: expected success, histograms, scene or compare"),
    })
}

/// `crisp figure --panel compare`: a results folder's groups, mean and seed band of `column`.
fn compare_figure(folder: &Path, column: &str, by_steps: bool) -> Result<crisp_record::figure::Figure> {
    let runs = crisp_sweep::compare::find_runs(folder)?;
    if runs.is_empty() {
        bail!("{}: no run folders (<method>-seed<k>/metrics.csv) inside", folder.display());
    }
    let curves = crisp_sweep::compare::curves(&runs, column)?;
    let palette = crisp_record::figure::SERIES_RGB;
    let groups: Vec<crisp_record::figure::BandGroup> = curves.iter().enumerate().map(|(i, c)| (c.label(), palette[i % palette.len()], c.points(by_steps))).collect();
    let name = folder.file_name().map_or_else(|| folder.display().to_string(), |n| n.to_string_lossy().into_owned());
    let title = format!("{name} · {column} (mean, band from the lowest to the highest seed)");
    Ok(crisp_record::figure::band_curves(&title, if by_steps { "env steps" } else { "epoch" }, column, &groups)?)
}

/// Writes `figure` to `out` in the format its extension names, atomically.
fn write_figure(figure: &crisp_record::figure::Figure, out: &Path, size: crisp_record::figure::Size, theme: crisp_record::figure::Theme) -> Result<()> {
    let format: crisp_record::figure::Format = out.extension().and_then(|e| e.to_str()).unwrap_or_default().parse().with_context(|| format!("--out {}", out.display()))?;
    let bytes = crisp_record::figure::render(figure, format, size, theme)?;
    crisp_expert::write_atomically(out, &bytes).with_context(|| format!("{}", out.display()))?;
    out!("wrote {} ({} {}x{})", out.display(), format.extension(), size.width, size.height);
    Ok(())
}

/// `crisp parse`: with a checkpoint's primitive, or (`checkpoint` = None) the hand-made one of
/// the demo file's task.
fn parse(demos_path: &Path, checkpoint: Option<&Path>, variant: Option<crisp::pip::PipVariant>, attempts: bool, rrd: Option<&Path>, gif: Option<(&Path, usize)>) -> Result<()> {
    let (task, pip, parsed_with, demos, parsed) = if let Some(checkpoint) = checkpoint {
        let dir = crisp::checkpoint::resolve(checkpoint)?;
        let trainer = crisp::trainer::Trainer::from_checkpoint(&dir)?;
        let task = trainer.config().task.name;
        let demos = DemoSet::load(demos_path, Some(task.make().spec()))?;
        let mut pip = trainer.config().pip.parser(crisp::method::Parsing::Pip);
        if let Some(v) = variant {
            pip.variant = v;
        }
        let progress = bar(1, "parse");
        let parsed = trainer.parse(&demos.episodes, &pip)?;
        progress.finish_and_clear();
        (task, pip, format!("checkpoint  {} ({} at epoch {})", dir.display(), trainer.config().method, trainer.epoch()), demos, parsed)
    } else {
        let task: TaskKind = DemoSet::load(demos_path, None)?.task.parse().with_context(|| format!("{}", demos_path.display()))?;
        let demos = DemoSet::load(demos_path, Some(task.make().spec()))?;
        let crisp::oracle::HandMade { primitive, label, mut pip } = crisp::oracle::HandMade::for_task(task);
        if let Some(v) = variant {
            pip.variant = v;
        }
        let progress = bar(1, "parse");
        let make = move || task.make();
        let parsed = crisp::pip::parse_all(&demos.episodes, &make, primitive.as_ref(), &pip)?;
        progress.finish_and_clear();
        (task, pip, format!("primitive   hand-made: {label}"), demos, parsed)
    };
    let env = task.make();
    let stats = crisp::pip::stats(&demos.episodes, &parsed, &env.spec().subgoal_metric);
    out!("{parsed_with}");
    out!("demos       {} ({} episodes)", demos_path.display(), demos.episodes.len());
    out!("variant     {} (reach budget {} steps)", pip.variant, pip.reach_budget);
    out!("segments    {:.2} per demo, mean subgoal distance {:.3}", stats.segments_per_demo, stats.mean_subgoal_distance);
    out!("attempts    {:.1}% missed, {} primitive steps", 100.0 * stats.failed_fraction, stats.rollout_steps);
    out!("D_g         {} subgoal transitions", parsed.iter().map(|p| p.transitions.len()).sum::<usize>());
    for (i, p) in parsed.iter().enumerate() {
        let t = &p.trace;
        let segments: Vec<String> = t.segments.iter().map(|s| format!("{}->{}", s.start, s.end)).collect();
        out!("  demo {i:>3}  length {:>3}  {} attempts, {} missed  segments {}", demos.episodes[i].len(), t.attempts.len(), t.failed_attempts().count(), segments.join(" "));
        if attempts {
            for a in &t.attempts {
                out!(
                    "      from {:>3} to {:>3}: {}  closest {:.4}  steps {}",
                    a.from,
                    a.candidate,
                    if a.reached { "reached" } else { "MISSED " },
                    a.closest_distance,
                    a.steps_used
                );
            }
        }
    }
    if let Some((path, i)) = gif {
        let (Some(demo), Some(p)) = (demos.episodes.get(i), parsed.iter().find(|p| p.trace.demo == i)) else {
            bail!("--gif-demo {i}: the file has {} demos", demos.episodes.len());
        };
        let bytes = crisp_record::video::pip_gif(task, demo, p, 640, 480)?;
        crisp_expert::demo::write_atomically(path, &bytes).with_context(|| format!("{}", path.display()))?;
        out!("wrote {} (demo {i}, {} frames)", path.display(), p.trace.attempts.len() + 1);
    }
    if let Some(path) = rrd {
        #[cfg(feature = "rrd")]
        {
            crisp_record::record_pip(path, task, &demos.episodes, &parsed, &pip.variant.to_string())?;
            out!("wrote {}", path.display());
        }
        #[cfg(not(feature = "rrd"))]
        bail!("--rrd {}: this crisp was built without rerun (--no-default-features); build it with the default features", path.display());
    }
    Ok(())
}

/// `crisp oracle`: [`crisp::oracle::subgoal_oracle`] on each task's bundled demos, the
/// subgoals parsed with the hand-made primitive and pursued by it (S4a) or by a checkpoint's
/// learned primitive (S4b).
fn oracle(tasks: &[TaskKind], checkpoint: Option<&Path>) -> Result<()> {
    let learned = checkpoint.map(crisp::primitive::TrainedPrimitive::from_checkpoint).transpose()?;
    let tasks = match &learned {
        Some((_, p)) => vec![p.task],
        None if tasks.is_empty() => vec![TaskKind::Maze, TaskKind::Pick, TaskKind::Bin, TaskKind::Hollow, TaskKind::Kitchen],
        None => tasks.to_vec(),
    };
    for task in tasks {
        let (name, bytes) = crisp::bundled_demos(task);
        let demos = DemoSet::from_npz_bytes(name, bytes, Some(task.make().spec()))?;
        let crisp::oracle::HandMade { primitive, label, pip } = crisp::oracle::HandMade::for_task(task);
        let (actor, label): (&dyn crisp::pip::Primitive, String) = match &learned {
            Some((dir, p)) => (p, format!("subgoals parsed by the {label}, pursued by {} ({})", p.label, dir.display())),
            None => (primitive.as_ref(), label.to_owned()),
        };
        for s in crisp::oracle::subgoal_oracle(task, &demos.episodes, primitive.as_ref(), actor, &pip)? {
            out!(
                "{task}: {label}, {:.2} PIP subgoals per demo, low level {}: training instances success ever {:.2}, final {:.2}",
                s.subgoals_per_demo,
                if s.stop_on_reach { "stops on reach" } else { "runs all c steps" },
                s.success_ever,
                s.success_final
            );
        }
    }
    Ok(())
}

/// One task's env throughput.
#[derive(serde::Serialize)]
struct EnvThroughput {
    task: &'static str,
    steps: u64,
    seconds: f64,
    steps_per_s: f64,
}

fn bench_env(tasks: &[TaskKind], seconds: f64, out: &std::path::Path) -> Result<()> {
    use rand::{Rng, SeedableRng};
    let tasks = if tasks.is_empty() { TaskKind::ALL.to_vec() } else { tasks.to_vec() };
    let mut results = Vec::new();
    for task in tasks {
        let mut env = task.make();
        let dim = env.spec().action_dim;
        let horizon = env.spec().max_episode_steps;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut episode = 0;
        env.reset(episode);
        let (mut steps, mut t) = (0u64, 0usize);
        let start = std::time::Instant::now();
        while start.elapsed().as_secs_f64() < seconds {
            let action: Vec<f32> = (0..dim).map(|_| rng.random_range(-1.0..=1.0)).collect();
            env.step(&action)?;
            steps += 1;
            t += 1;
            if t == horizon {
                episode += 1;
                env.reset(episode % 100);
                t = 0;
            }
        }
        let took = start.elapsed().as_secs_f64();
        let r = EnvThroughput { task: task.name(), steps, seconds: took, steps_per_s: steps as f64 / took };
        out!("{:>7}: {:>9.0} env steps/s ({} steps in {:.1} s)", r.task, r.steps_per_s, r.steps, r.seconds);
        results.push(r);
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    crisp_expert::write_atomically(out, serde_json::to_string_pretty(&results)?.as_bytes()).with_context(|| format!("{}", out.display()))?;
    out!("wrote {}", out.display());
    Ok(())
}

fn bench(updates: usize, device: crisp::config::Compute, out: &std::path::Path) -> Result<()> {
    // The maze's low level: 124 observation + 3 goal inputs, 4 actions.
    let (obs_dim, action_dim) = (127, 4);
    let mut results = Vec::new();
    for (hidden, batch) in [(vec![256, 256, 256], 256), (vec![512, 512, 512], 1024)] {
        for activation in [crisp_learn::nn::Activation::Tanh, crisp_learn::nn::Activation::Relu] {
            // One learner on one core and on both; two learners (the hierarchy's two levels)
            // on a core each, and each with a pool of two (four threads on two cores).
            let layouts: &[(usize, usize)] = if device == crisp::config::Compute::Cpu { &[(1, 1), (1, 2), (2, 1), (2, 2)] } else { &[(1, 1), (2, 1)] };
            for &(learners, threads) in layouts {
                let r = crisp_learn::bench::sac_throughput(&hidden, activation, batch, obs_dim, action_dim, updates, learners, threads, device)
                    .with_context(|| format!("--device {device}"))?;
                // The roofline: the GEMM rate on the same threads at the update's main shape.
                let r = crisp_learn::bench::with_roofline(r, 1.0).with_context(|| format!("--device {device}"))?;
                out!(
                    "{} {}x{} {:?} batch {:>4}, {} learner(s) at once, {} thread(s) each: {:>7.1} updates/s, {:.2} GFLOP each, {:.1} % of {:.1} GFLOP/s GEMM",
                    device,
                    hidden.len(),
                    hidden[0],
                    activation,
                    batch,
                    learners,
                    threads,
                    r.updates_per_s,
                    r.flops_per_update / 1e9,
                    100.0 * r.roofline_fraction,
                    r.gemm_gflops
                );
                results.push(r);
            }
        }
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let json = serde_json::to_string_pretty(&results)?;
    crisp_expert::write_atomically(out, json.as_bytes()).with_context(|| format!("{}", out.display()))?;
    out!("wrote {}", out.display());
    Ok(())
}
