//! Exports: the selected run or the PIP stepper's trace as a rerun `.rrd` or as MCAP, and the
//! window as PNG. Native only (the web build has no files); files go to the work directory and
//! are written to a temporary name, then renamed.

use std::sync::{Arc, Mutex};

#[cfg(not(target_arch = "wasm32"))]
use crisp::pip::Parsed;

use crate::WorkbenchApp;

/// Where the integration delivers a requested screenshot.
#[derive(Clone, Default)]
pub struct ScreenshotSlot(Arc<Mutex<Option<Arc<egui::ColorImage>>>>);

impl ScreenshotSlot {
    /// Asks the integration for a screenshot; its arrival wakes the frame loop.
    fn request(&self, ctx: &egui::Context) {
        let slot = self.0.clone();
        let wake = ctx.clone();
        ctx.request_screenshot(move |image| {
            if let Ok(mut s) = slot.lock() {
                *s = Some(image);
            }
            wake.request_repaint();
        });
    }
}

impl WorkbenchApp {
    pub(crate) fn export_menu(&mut self, ui: &mut egui::Ui) {
        if !crate::platform::EXPORTS {
            ui.label(egui::RichText::new("exports need the desktop app").weak());
        }
        #[cfg(not(target_arch = "wasm32"))]
        ui.menu_button("Export", |ui| {
            ui.horizontal(|ui| {
                let l = ui.label("to folder");
                let mut dir = self.state.work_dir.display().to_string();
                if ui.text_edit_singleline(&mut dir).labelled_by(l.id).changed() {
                    self.state.work_dir = dir.into();
                }
            });
            let run = self.export_run_index();
            let run_name = run.map(|i| self.runs.list[i].name.clone());
            ui.add_enabled_ui(run.is_some(), |ui| {
                let label = run_name.as_deref().unwrap_or("no run");
                if ui.button(format!("Run {label} as .rrd")).clicked() {
                    self.export_run(false);
                    ui.close();
                }
                if ui.button(format!("Run {label} as MCAP")).clicked() {
                    self.export_run(true);
                    ui.close();
                }
            });
            let has_pip = self.pip.sides[0].parsed.is_some();
            ui.add_enabled_ui(has_pip, |ui| {
                if ui.button("PIP trace as .rrd").clicked() {
                    self.export_pip(false);
                    ui.close();
                }
                if ui.button("PIP trace as MCAP").clicked() {
                    self.export_pip(true);
                    ui.close();
                }
            });
            if ui.button("Window as PNG").clicked() {
                self.screenshot.request(ui.ctx());
                ui.close();
            }
        });
    }

    /// The run an export refers to: the one on the curriculum tab, else the newest.
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    fn export_run_index(&self) -> Option<usize> {
        let n = self.runs.list.len();
        (n > 0).then(|| if self.curriculum.run < n { self.curriculum.run } else { n - 1 })
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn export_path(&self, stem: &str, ext: &str) -> Result<std::path::PathBuf, String> {
        let dir = &self.state.work_dir;
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let clean: String = stem.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
        Ok(dir.join(format!("{clean}.{ext}")))
    }

    /// Writes the export run (see the menu) as `.rrd` or MCAP into the work directory.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn export_run(&mut self, mcap: bool) {
        let Some(i) = self.export_run_index() else { return };
        let run = &self.runs.list[i];
        let result = self.export_path(&run.name, if mcap { "mcap" } else { "rrd" }).and_then(|path| {
            let r = if mcap {
                crisp_record::mcap_export::write_run(&path, &run.config, &run.history)
            } else {
                crisp_record::record_history(&path, &run.name, run.config.task.name, &run.history, &run.demos, run.last_pip.as_deref())
            };
            r.map(|()| path).map_err(|e| e.to_string())
        });
        self.report_export(result);
    }

    /// Writes the stepper's current trace (first side) as `.rrd` or MCAP.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn export_pip(&mut self, mcap: bool) {
        let (Some(parsed), Some(demos)) = (self.pip.sides[0].parsed.clone(), self.demos.set.clone()) else { return };
        let variant = self.state.pip.variants[0].to_string();
        let task = self.task();
        let stem = format!("pip-demo{}-{}", parsed.trace.demo, variant.replace(':', "-"));
        let result = self.export_path(&stem, if mcap { "mcap" } else { "rrd" }).and_then(|path| {
            let parsed = [Parsed::clone(&parsed)];
            let r = if mcap {
                crisp_record::mcap_export::write_pip(&path, &variant, 0, &demos.episodes, &parsed)
            } else {
                crisp_record::record_pip(&path, task, &demos.episodes, &parsed, &variant)
            };
            r.map(|()| path).map_err(|e| e.to_string())
        });
        self.report_export(result);
    }

    /// Writes the demos *Run expert* made to `demos-<task>-seed<k>.npz` in the export folder
    /// (atomically: a temporary file, then renamed).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn save_generated_demos(&mut self, seed: u64) {
        let Some(set) = self.demos.set.clone() else { return };
        let result = self.export_path(&format!("demos-{}-seed{seed}", set.task), "npz").and_then(|path| set.save(&path).map(|()| path).map_err(|e| e.to_string()));
        self.report_export(result);
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn report_export(&mut self, result: Result<std::path::PathBuf, String>) {
        match result {
            Ok(path) => self.notify(format!("wrote {}", path.display()), false),
            Err(e) => self.notify(format!("export failed: {e}"), true),
        }
    }

    /// Saves a delivered screenshot as PNG; drives `--screenshot`. The shot waits for its delay
    /// and then for the window to settle: no PIP parse running or policy being read, its
    /// `--pip-steps` taken, no demo file loading (for at most a minute more, so a slow build still gets its shot).
    pub(crate) fn export_logic(&mut self, ctx: &egui::Context) {
        let settled = !self.pip.parsing() && !self.pip.opening() && self.pip.pending_steps == 0 && !self.loading_demos();
        if let Some((_, deadline, requested)) = &mut self.autoshot
            && !*requested
        {
            let now = web_time::Instant::now();
            if now >= *deadline && (settled || now >= *deadline + web_time::Duration::from_mins(1)) {
                *requested = true;
                self.screenshot.request(ctx);
            } else {
                ctx.request_repaint_after(web_time::Duration::from_millis(50));
            }
        }
        // Taken either way, so a shot the web cannot save does not linger.
        #[cfg_attr(target_arch = "wasm32", allow(unused_variables))]
        let image = self.screenshot.0.lock().ok().and_then(|mut s| s.take());
        #[cfg(not(target_arch = "wasm32"))]
        if let Some(image) = &image
            && let Some((path, _, _)) = self.autoshot.take()
        {
            match save_png(&path, image) {
                Ok(()) => eprintln!("wrote {}", path.display()),
                Err(e) => eprintln!("screenshot failed: {e}"),
            }
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        #[cfg(not(target_arch = "wasm32"))]
        if let Some(image) = image {
            let tab = self.state.tab.label().replace(' ', "-").to_lowercase();
            let result = self.export_path(&format!("view-{tab}"), "png").and_then(|path| save_png(&path, &image).map(|()| path));
            self.report_export(result);
        }
    }
}

/// Writes an egui image as PNG (to a temporary file, then renamed).
#[cfg(not(target_arch = "wasm32"))]
pub fn save_png(path: &std::path::Path, image: &egui::ColorImage) -> Result<(), String> {
    let [w, h] = image.size;
    let rgba: Vec<u8> = image.pixels.iter().flat_map(egui::Color32::to_array).collect();
    let mut bytes = Vec::new();
    image::write_buffer_with_format(&mut std::io::Cursor::new(&mut bytes), &rgba, w as u32, h as u32, image::ExtendedColorType::Rgba8, image::ImageFormat::Png)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    crisp_expert::write_atomically(path, &bytes).map_err(|e| format!("{}: {e}", path.display()))
}
