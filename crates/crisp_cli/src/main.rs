//! `crisp`: the command line face of CRISP Workbench.
//!
//! A thin layer over the library crates: it parses arguments, shows progress, and turns every
//! error into one line on stderr and a non-zero exit code.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use crisp_env::TaskKind;
use crisp_expert::DemoSet;
use indicatif::{ProgressBar, ProgressStyle};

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
        /// The task (maze).
        #[arg(long)]
        task: TaskKind,
        /// How many successful demos to keep.
        #[arg(long, default_value_t = 100)]
        count: usize,
        /// The generator's seed: the same seed gives the same file, byte for byte.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Where to write the demo file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Train a method on a task; writes the resolved config and per-epoch metrics to --out.
    Train {
        /// The task (maze).
        #[arg(long, default_value = "maze")]
        task: TaskKind,
        /// crisp-irl, crisp-bc, crisp-rpl, rpl, hier, hier-neg or flat.
        #[arg(long, default_value = "crisp-irl")]
        method: crisp::config::Method,
        /// Seed of the run.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// A TOML file with any `TrainConfig` fields (task, method and seed flags override it).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Start from the paper's table (3x512 networks, batch 1024) instead of the CPU preset.
        #[arg(long)]
        paper: bool,
        /// Number of epochs (one training episode each).
        #[arg(long)]
        epochs: Option<usize>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Measure SAC update throughput (updates/s) at the paper's and the CPU preset's shapes and
    /// write the results to --out (JSON).
    Bench {
        /// Updates timed per learner and shape.
        #[arg(long, default_value_t = 50)]
        updates: usize,
        /// Where to write the results.
        #[arg(long, default_value = "docs/results/sac_throughput.json")]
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
            let message: Vec<&str> = text
                .lines()
                .take_while(|l| !l.trim().is_empty() && !l.starts_with("Usage:"))
                .map(str::trim)
                .collect();
            eprintln!("{} (see `crisp --help`)", message.join(" "));
            return ExitCode::from(2);
        }
    };
    let level = match cli.verbose {
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| level.into()))
        .with_writer(std::io::stderr)
        .init();
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(command: Command) -> Result<()> {
    match command {
        Command::Demos { task, count, seed, out } => demos(task, count, seed, &out),
        Command::Inspect { file, episodes } => inspect(&file, episodes),
        Command::Bench { updates, out } => bench(updates, &out),
        Command::Train { task, method, seed, config, paper, epochs, out } => train(task, method, seed, config.as_deref(), paper, epochs, &out),
    }
}

fn bar(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} {msg} ({elapsed})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix(what.to_owned());
    bar
}

fn demos(task: TaskKind, count: usize, seed: u64, out: &std::path::Path) -> Result<()> {
    if count == 0 {
        bail!("--count must be at least 1");
    }
    tracing::info!(%task, count, seed, out = %out.display(), "generating demos");
    let progress = bar(count as u64, "demos");
    let generated = crisp_expert::generate(task, count, seed, &|_attempts, kept| {
        progress.set_position(kept as u64);
    });
    progress.finish_and_clear();
    let kept = generated.demos.episodes.len();
    let attempts = kept + generated.failures.len();
    println!("{kept} of {attempts} attempts reached the goal; {} failed", generated.failures.len());
    for (k, layout, why) in &generated.failures {
        println!("  attempt {k} (layout {layout}): {why}");
    }
    if kept < count {
        bail!("only {kept} of the {count} requested demos succeeded; nothing written");
    }
    generated.demos.save(out)?;
    println!("wrote {} demos to {}", kept, out.display());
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
    println!("file        {}", file.display());
    println!("task        {} (generator {}, seed {})", demos.task, demos.generator, demos.generator_seed);
    println!("episodes    {}", demos.episodes.len());
    println!(
        "lengths     min {} / mean {:.1} / max {} ({} transitions)",
        lengths.iter().min().unwrap_or(&0),
        total as f64 / lengths.len().max(1) as f64,
        lengths.iter().max().unwrap_or(&0),
        total
    );
    println!("dims        observation {} / goal {} / action {}", demos.obs_dim, demos.goal_dim, demos.action_dim);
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
            println!("{l}");
        }
    }
    println!("replay      {ok}/{} reach the goal; max state error {worst_error:.2e}", demos.episodes.len());
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn train(
    task: TaskKind,
    method: crisp::config::Method,
    seed: u64,
    config_file: Option<&std::path::Path>,
    paper: bool,
    epochs: Option<usize>,
    out: &std::path::Path,
) -> Result<()> {
    use std::io::Write as _;
    let mut config = match config_file {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
            toml::from_str::<crisp::config::TrainConfig>(&text).with_context(|| format!("{}: invalid config", path.display()))?
        }
        None if paper => crisp::config::TrainConfig::paper(),
        None => crisp::config::TrainConfig::default(),
    };
    config.task = task;
    config.method = method;
    config.seed = seed;
    if let Some(e) = epochs {
        config.epochs = e;
    }
    config.validate().map_err(|e| anyhow::anyhow!("invalid config: {e}"))?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let resolved = toml::to_string_pretty(&config).context("cannot encode the config")?;
    crisp_expert::write_atomically(&out.join("config.toml"), resolved.as_bytes()).with_context(|| format!("{}", out.display()))?;
    tracing::info!("resolved config:\n{resolved}");

    let mut trainer = crisp::trainer::Trainer::new(config.clone())?;
    let csv_path = out.join("metrics.csv");
    let mut csv = std::io::BufWriter::new(std::fs::File::create(&csv_path).with_context(|| format!("{}", csv_path.display()))?);
    writeln!(csv, "epoch,env_steps,train_success,subgoal_reach,test_success,nonstationarity,low_critic,low_actor,low_regularizer,low_entropy,high_critic,high_actor,high_regularizer,high_entropy,disc_low_expert,disc_low_policy,disc_high_expert,disc_high_policy,pip_segments_per_demo,pip_mean_subgoal_distance,pip_failed_fraction,env_steps_per_s,updates_per_s")?;
    let progress = bar(config.epochs as u64, method.name());
    let opt = |v: Option<f32>| v.map(|x| x.to_string()).unwrap_or_default();
    let mut last_success = None;
    while !trainer.finished() {
        let m = trainer.step_epoch()?.metrics;
        let h = m.high.clone().unwrap_or_default();
        writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            m.epoch,
            m.env_steps,
            u8::from(m.train_success),
            opt(m.subgoal_reach),
            opt(m.test_success),
            opt(m.nonstationarity),
            m.low.critic,
            m.low.actor,
            m.low.regularizer,
            m.low.entropy,
            if m.high.is_some() { h.critic.to_string() } else { String::new() },
            if m.high.is_some() { h.actor.to_string() } else { String::new() },
            if m.high.is_some() { h.regularizer.to_string() } else { String::new() },
            if m.high.is_some() { h.entropy.to_string() } else { String::new() },
            opt(m.disc_low.as_ref().map(|d| d.expert_mean)),
            opt(m.disc_low.as_ref().map(|d| d.policy_mean)),
            opt(m.disc_high.as_ref().map(|d| d.expert_mean)),
            opt(m.disc_high.as_ref().map(|d| d.policy_mean)),
            opt(m.pip.as_ref().map(|p| p.segments_per_demo)),
            opt(m.pip.as_ref().map(|p| p.mean_subgoal_distance)),
            opt(m.pip.as_ref().map(|p| p.failed_fraction)),
            m.env_steps_per_s,
            m.updates_per_s
        )?;
        if let Some(s) = m.test_success {
            csv.flush()?;
            last_success = Some(s);
        }
        progress.set_message(format!("test success {}", last_success.map_or("-".into(), |s| format!("{s:.2}"))));
        progress.inc(1);
    }
    csv.flush()?;
    progress.finish_and_clear();
    println!(
        "{} on {} (seed {seed}): {} epochs, final test success {}; wrote {}",
        method,
        task,
        config.epochs,
        last_success.map_or("-".into(), |s| format!("{s:.2}")),
        out.display()
    );
    Ok(())
}

fn bench(updates: usize, out: &std::path::Path) -> Result<()> {
    // The maze's low level: 124 observation + 3 goal inputs, 4 actions.
    let (obs_dim, action_dim) = (127, 4);
    let mut results = Vec::new();
    for (hidden, batch) in [(vec![256, 256, 256], 256), (vec![512, 512, 512], 1024)] {
        for activation in [crisp_learn::nn::Activation::Tanh, crisp_learn::nn::Activation::Relu] {
            for learners in [1, 2] {
                let r = crisp_learn::bench::sac_throughput(&hidden, activation, batch, obs_dim, action_dim, updates, learners);
                println!(
                    "{}x{} {:?} batch {:>4}, {} learner(s) at once: {:>7.1} updates/s",
                    hidden.len(),
                    hidden[0],
                    activation,
                    batch,
                    learners,
                    r.updates_per_s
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
    println!("wrote {}", out.display());
    Ok(())
}
