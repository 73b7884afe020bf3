//! The workbench's native entry point: `cargo run -p crisp_workbench --release`.
//!
//! Flags (all optional): `--tab scene|pip|curriculum|training` opens a tab;
//! `--screenshot FILE.png` saves the window once it has drawn, then quits (headless checks
//! under Xvfb use it); `--reset` starts from default settings instead of the saved ones.

#[cfg(not(target_arch = "wasm32"))]
fn main() -> anyhow::Result<()> {
    use crisp_workbench::{Tab, WorkbenchApp};

    let mut tab = None;
    let mut screenshot = None;
    let mut reset = false;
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
            "--screenshot" => screenshot = Some(std::path::PathBuf::from(args.next().ok_or_else(|| anyhow::anyhow!("--screenshot needs a file"))?)),
            "--reset" => reset = true,
            "-h" | "--help" => {
                println!("crisp_workbench [--tab scene|pip|curriculum|training] [--screenshot FILE.png] [--reset]");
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
            if let Some(t) = tab {
                app.open_tab(t);
            }
            if let Some(path) = screenshot {
                app.screenshot_and_quit(path, 10);
            }
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the workbench window failed: {e}"))
}

// The web build starts from the library (see the web issue); the binary is native only.
#[cfg(target_arch = "wasm32")]
fn main() {}
