//! The workbench's native entry point: `cargo run -p crisp_workbench --release`.

#[cfg(not(target_arch = "wasm32"))]
fn main() -> anyhow::Result<()> {
    let options = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        viewport: egui::ViewportBuilder::default().with_inner_size([1200.0, 800.0]).with_title("CRISP Workbench"),
        ..Default::default()
    };
    eframe::run_native(
        "CRISP Workbench",
        options,
        Box::new(|cc| Ok(Box::new(crisp_workbench::WorkbenchApp::new(cc)))),
    )
    .map_err(|e| anyhow::anyhow!("the workbench window failed: {e}"))
}

// The web build starts from the library (see the web issue); the binary is native only.
#[cfg(target_arch = "wasm32")]
fn main() {}
