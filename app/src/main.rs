//! The workbench's native entry point: `cargo run -p crisp_workbench --release`. Its flags
//! (all optional, [`Flags`]; `--help` lists them with every task, tab and method) open a task,
//! a tab or a demo, step the PIP stepper, start small runs, and save a screenshot and quit.

/// The flags; `--help` lists them with every task, tab and method.
#[cfg(not(target_arch = "wasm32"))]
#[derive(clap::Parser)]
#[command(name = "crisp_workbench", about = "The CRISP Workbench: demos, the PIP stepper, curricula and training, on bundled data.")]
struct Flags {
    /// Open a task with its bundled demos.
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(crisp_env::TaskKind::ALL.map(crisp_env::TaskKind::name)))]
    task: Option<String>,
    /// Open a tab.
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(crisp_workbench::Tab::ALL.map(crisp_workbench::Tab::name)))]
    tab: Option<String>,
    /// Select demo N (and its layout).
    #[arg(long, value_name = "N")]
    demo: Option<usize>,
    /// Take N steps of the PIP stepper once the first parse is there.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pip_steps: usize,
    /// Show the paper's and the authors' PIP variants side by side.
    #[arg(long)]
    compare: bool,
    /// Start a small run of METHOD (the smoke preset, 200 epochs); repeatable.
    #[arg(long, value_name = "METHOD", value_parser = clap::builder::PossibleValuesParser::new(crisp::config::Method::ALL.map(crisp::config::Method::name)))]
    train: Vec<String>,
    /// Save the window as PNG once it has drawn and settled (no PIP parse, policy read or demo
    /// load running), then quit; headless checks under Xvfb use it.
    #[arg(long, value_name = "FILE.png")]
    screenshot: Option<std::path::PathBuf>,
    /// With --screenshot: repaint back to back, and write the percentiles of every frame's CPU
    /// time and of the time between frames after the first second to this file when the run
    /// quits.
    #[arg(long, value_name = "FILE.json", requires = "screenshot")]
    frame_times: Option<std::path::PathBuf>,
    /// Seconds to wait before the screenshot.
    #[arg(long, value_name = "SECONDS", default_value_t = 1.5)]
    shot_delay: f64,
    /// Start from default settings instead of the saved ones.
    #[arg(long)]
    reset: bool,
    /// Generate N demos with the task's expert (Run expert), 1..=500.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=500))]
    generate: Option<u16>,
    /// Open a results folder (`docs/results/<name>/` or a sweep folder) in the Training tab's
    /// comparison: every method's mean and seed band.
    #[arg(long, value_name = "FOLDER")]
    results: Option<String>,
    /// Open the Scene tab's and the PIP stepper's scenes in this view (3d: the perspective view).
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(crisp_workbench::scene_view::ViewChoice::NAMES))]
    view: Option<String>,
}

#[cfg(not(target_arch = "wasm32"))]
fn main() -> anyhow::Result<()> {
    use clap::Parser;
    use crisp_workbench::{Launch, WorkbenchApp};

    let flags = Flags::parse();
    // The parsers above accept only known names, so these parse.
    let task = flags.task.as_deref().map(str::parse::<crisp_env::TaskKind>).transpose().map_err(|e| anyhow::anyhow!("--task: {e}"))?;
    let tab = flags.tab.as_deref().map(str::parse::<crisp_workbench::Tab>).transpose().map_err(|e| anyhow::anyhow!("--{e}"))?;
    let train = flags.train.iter().map(|m| m.parse::<crisp::config::Method>()).collect::<Result<Vec<_>, _>>().map_err(|e| anyhow::anyhow!("--train: {e}"))?;
    if !flags.shot_delay.is_finite() || flags.shot_delay < 0.0 {
        anyhow::bail!("--shot-delay: seconds are finite and non-negative, got {}", flags.shot_delay);
    }
    let view = flags.view.as_deref().map(str::parse::<crisp_workbench::scene_view::ViewChoice>).transpose().map_err(|e| anyhow::anyhow!("--{e}"))?;
    let Flags { demo, pip_steps, compare, screenshot, shot_delay: delay, reset, results, generate, frame_times, .. } = flags;
    let launch = Launch { task, tab, demo, pip_steps, compare, train, reset, generate: generate.map(usize::from), results, view };
    let options = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        // The 3-D view draws its bodies with a depth test inside egui's render pass.
        depth_buffer: crisp_workbench::scene_gpu::DEPTH_BITS,
        viewport: egui::ViewportBuilder::default().with_inner_size([1280.0, 800.0]).with_title("CRISP Workbench"),
        ..Default::default()
    };
    eframe::run_native(
        "CRISP Workbench",
        options,
        Box::new(move |cc| {
            let mut app = if launch.reset || screenshot.is_some() { WorkbenchApp::with_state(crisp_workbench::AppState::default()) } else { WorkbenchApp::new(cc) };
            launch.apply(&mut app).map_err(|e| anyhow::anyhow!("--{e}"))?;
            let depth = eframe::egui_wgpu::depth_format_from_bits(crisp_workbench::scene_gpu::DEPTH_BITS, 0);
            crisp_workbench::scene_gpu::install(cc, depth);
            if let Some(path) = screenshot {
                app.screenshot_and_quit(path, std::time::Duration::from_secs_f64(delay));
            }
            if let Some(path) = frame_times {
                app.log_frames(path);
            }
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the workbench window failed: {e}"))
}

// The web build starts from the library (`crisp_workbench::web::WebHandle`, which
// `web/index.html` calls); the binary is native only.
#[cfg(target_arch = "wasm32")]
fn main() {}
