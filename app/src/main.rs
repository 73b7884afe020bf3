//! The workbench's native entry point: `cargo run -p crisp_workbench --release`.
//!
//! Flags (all optional): `--task maze|pick|bin|hollow` opens a task with its bundled demos;
//! `--tab scene|pip|curriculum|training` opens a tab;
//! `--screenshot FILE.png` saves the window once it has drawn and settled (no PIP parse or demo load running), then quits (headless checks
//! under Xvfb use it); `--demo N` selects a demo; `--pip-steps N` takes N steps of the PIP
//! stepper; `--compare` shows the paper's and the authors' PIP side by side; `--train METHOD` (repeatable) starts a small run of the method (the Smoke preset,
//! 200 epochs); `--shot-delay S` waits S seconds before the screenshot (1.5); `--reset` starts from default settings instead of the saved ones.

#[cfg(not(target_arch = "wasm32"))]
fn main() -> anyhow::Result<()> {
    use crisp_workbench::{Tab, WorkbenchApp};

    let mut tab = None;
    let mut task = None;
    let mut screenshot = None;
    let mut reset = false;
    let mut pip_steps = 0;
    let mut demo = None;
    let mut delay = 1.5f64;
    let mut train = Vec::new();
    let mut compare = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--tab" => {
                let name = args.next().unwrap_or_default();
                tab = Some(match name.as_str() {
                    "scene" => Tab::Scene,
                    "pip" => Tab::Pip,
                    "curriculum" => Tab::Curriculum,
                    "training" => Tab::Training,
                    other => anyhow::bail!("--tab: unknown tab {other:?} (scene, pip, curriculum, training)"),
                });
            }
            "--task" => task = Some(args.next().unwrap_or_default().parse::<crisp_env::TaskKind>().map_err(|e| anyhow::anyhow!("--task: {e}"))?),
            "--screenshot" => screenshot = Some(std::path::PathBuf::from(args.next().ok_or_else(|| anyhow::anyhow!("--screenshot needs a file"))?)),
            "--reset" => reset = true,
            "--compare" => compare = true,
            "--shot-delay" => delay = args.next().and_then(|n| n.parse().ok()).ok_or_else(|| anyhow::anyhow!("--shot-delay needs seconds"))?,
            "--train" => train.push(args.next().unwrap_or_default().parse::<crisp::config::Method>().map_err(|e| anyhow::anyhow!("--train: {e}"))?),
            "--pip-steps" => pip_steps = args.next().and_then(|n| n.parse().ok()).ok_or_else(|| anyhow::anyhow!("--pip-steps needs a number"))?,
            "--demo" => demo = Some(args.next().and_then(|n| n.parse().ok()).ok_or_else(|| anyhow::anyhow!("--demo needs a demo index"))?),
            "-h" | "--help" => {
                println!(
                    "crisp_workbench [--task maze|pick|bin|hollow] [--tab scene|pip|curriculum|training] [--demo N] [--pip-steps N] [--compare] [--train METHOD]... [--screenshot FILE.png [--shot-delay SECONDS]] [--reset]"
                );
                return Ok(());
            }
            other => anyhow::bail!("unknown argument {other:?} (try --help)"),
        }
    }
    let options = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        viewport: egui::ViewportBuilder::default().with_inner_size([1280.0, 800.0]).with_title("CRISP Workbench"),
        ..Default::default()
    };
    eframe::run_native(
        "CRISP Workbench",
        options,
        Box::new(move |cc| {
            let mut app = if reset || screenshot.is_some() { WorkbenchApp::with_state(crisp_workbench::AppState::default()) } else { WorkbenchApp::new(cc) };
            if let Some(t) = task {
                app.open_task(t);
            }
            if let Some(t) = tab {
                app.open_tab(t);
            }
            if demo.is_some() {
                app.select_demo(demo);
            }
            app.queue_pip_steps(pip_steps);
            if compare {
                app.set_pip_compare(true);
            }
            for method in train {
                let config = crisp::config::TrainConfig::smoke().with(|w| {
                    w.method = method;
                    w.budget.epochs = 200;
                    w.task.name = app.task();
                });
                app.start_run(config).map_err(|e| anyhow::anyhow!("--train {method}: {e}"))?;
            }
            if let Some(path) = screenshot {
                app.screenshot_and_quit(path, std::time::Duration::from_secs_f64(delay));
            }
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the workbench window failed: {e}"))
}

// The web build starts from the library (a web entry point is not built yet); the binary is native only.
#[cfg(target_arch = "wasm32")]
fn main() {}
