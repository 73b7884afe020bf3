//! Exports: the selected run or the PIP stepper's trace as a rerun `.rrd` (native) or as MCAP,
//! the training config as TOML, generated demos as `.npz`, and the window as PNG. Natively files
//! go to the export folder, written to a temporary name, then renamed; on the web they are
//! downloads ([`crate::platform::deliver`]).

use std::sync::{Arc, Mutex};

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
        ui.menu_button("Export", |ui| {
            #[cfg(not(target_arch = "wasm32"))]
            ui.horizontal(|ui| {
                let l = ui.label("to folder");
                let mut dir = self.state.work_dir.display().to_string();
                if ui.text_edit_singleline(&mut dir).labelled_by(l.id).changed() {
                    self.state.work_dir = dir.into();
                }
            });
            #[cfg(target_arch = "wasm32")]
            ui.label(egui::RichText::new("exports download through the browser").weak());
            let run = self.export_run_index();
            let run_name = run.map(|i| self.runs.list[i].name.clone());
            ui.add_enabled_ui(run.is_some(), |ui| {
                let label = run_name.as_deref().unwrap_or("no run");
                ui.add_enabled_ui(crate::platform::RRD, |ui| {
                    if ui.button(format!("Run {label} as .rrd")).on_disabled_hover_text(RRD_ON_THE_WEB).clicked() {
                        self.export_run(false);
                        ui.close();
                    }
                });
                if ui.button(format!("Run {label} as MCAP")).clicked() {
                    self.export_run(true);
                    ui.close();
                }
            });
            let has_pip = self.pip.sides[0].parsed.is_some();
            ui.add_enabled_ui(has_pip, |ui| {
                ui.add_enabled_ui(crate::platform::RRD, |ui| {
                    if ui.button("PIP trace as .rrd").on_disabled_hover_text(RRD_ON_THE_WEB).clicked() {
                        self.export_pip(false);
                        ui.close();
                    }
                });
                if ui.button("PIP trace as MCAP").clicked() {
                    self.export_pip(true);
                    ui.close();
                }
                if ui.button("PIP playback as GIF").on_hover_text("the stepper's demo, a frame per primitive attempt").clicked() {
                    self.export_pip_gif();
                    ui.close();
                }
            });
            if ui.button("Training config as TOML").clicked() {
                self.export_config();
                ui.close();
            }
            if ui.button("Window as PNG").clicked() {
                self.screenshot.request(ui.ctx());
                ui.close();
            }
            if !crate::platform::RRD {
                ui.label(egui::RichText::new(RRD_ON_THE_WEB).weak());
            }
        });
    }

    /// The run an export refers to: the one on the curriculum tab, else the newest.
    fn export_run_index(&self) -> Option<usize> {
        let n = self.runs.list.len();
        (n > 0).then(|| if self.curriculum.run < n { self.curriculum.run } else { n - 1 })
    }

    /// A file name from `stem` (letters, digits, `-` and `_` kept, the rest `_`) and `ext`.
    fn export_name(stem: &str, ext: &str) -> String {
        let clean: String = stem.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
        format!("{clean}.{ext}")
    }

    /// Hands an export's bytes to the platform (a file in the export folder natively, a
    /// download on the web) and reports the outcome in the status bar.
    fn deliver(&mut self, name: &str, bytes: Result<Vec<u8>, String>) {
        let result = bytes.and_then(|b| crate::platform::deliver(&self.state.work_dir, name, &b));
        self.report_export(result);
    }

    /// Writes the export run (see the menu) as `.rrd` (native) or MCAP.
    pub fn export_run(&mut self, mcap: bool) {
        let Some(i) = self.export_run_index() else { return };
        let run = &self.runs.list[i];
        let name = Self::export_name(&run.name, if mcap { "mcap" } else { "rrd" });
        if mcap {
            let bytes = crisp_record::mcap_export::run_bytes(&name, &run.config, &run.history).map_err(|e| e.to_string());
            self.deliver(&name, bytes);
            return;
        }
        #[cfg(not(target_arch = "wasm32"))]
        {
            let result = self.export_path(&name).and_then(|path| {
                crisp_record::record_history(&path, &run.name, run.config.task.name, &run.history, &run.demos, run.last_pip.as_deref())
                    .map(|()| format!("wrote {}", path.display()))
                    .map_err(|e| e.to_string())
            });
            self.report_export(result);
        }
    }

    /// Writes the stepper's current parse (first side) as an animated GIF, a frame per attempt.
    pub fn export_pip_gif(&mut self) {
        let (Some(parsed), Some(demos)) = (self.pip.sides[0].parsed.clone(), self.demos.set.clone()) else { return };
        let i = parsed.trace.demo;
        let name = Self::export_name(&format!("pip-demo{i}-{}", self.state.pip.variants[0].to_string().replace(':', "-")), "gif");
        let bytes = match demos.episodes.get(i) {
            Some(demo) => crisp_record::video::pip_gif(self.task(), demo, &parsed, 480, 360).map_err(|e| e.to_string()),
            None => Err(format!("demo {i} is not in the loaded set")),
        };
        self.deliver(&name, bytes);
    }

    /// Writes the stepper's current trace (first side) as `.rrd` (native) or MCAP.
    pub fn export_pip(&mut self, mcap: bool) {
        let (Some(parsed), Some(demos)) = (self.pip.sides[0].parsed.clone(), self.demos.set.clone()) else { return };
        let variant = self.state.pip.variants[0].to_string();
        let name = Self::export_name(&format!("pip-demo{}-{}", parsed.trace.demo, variant.replace(':', "-")), if mcap { "mcap" } else { "rrd" });
        let parsed = [Parsed::clone(&parsed)];
        if mcap {
            let bytes = crisp_record::mcap_export::pip_bytes(&name, self.task(), &variant, &demos.episodes, &parsed).map_err(|e| e.to_string());
            self.deliver(&name, bytes);
            return;
        }
        #[cfg(not(target_arch = "wasm32"))]
        {
            let task = self.task();
            let result = self.export_path(&name).and_then(|path| {
                crisp_record::record_pip(&path, task, &demos.episodes, &parsed, &variant).map(|()| format!("wrote {}", path.display())).map_err(|e| e.to_string())
            });
            self.report_export(result);
        }
    }

    /// The Training tab's config as TOML (`crisp train --config` reads it).
    pub fn export_config(&mut self) {
        let config = &self.state.train.config;
        let name = Self::export_name(&format!("train-{}-{}", config.task.name, config.method), "toml");
        let bytes = config.to_toml().map(String::into_bytes).map_err(|e| e.to_string());
        self.deliver(&name, bytes);
    }

    /// The path of export `name` in the export folder, which is made if missing (native:
    /// the `.rrd` writer takes a path).
    #[cfg(not(target_arch = "wasm32"))]
    fn export_path(&self, name: &str) -> Result<std::path::PathBuf, String> {
        let dir = &self.state.work_dir;
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        Ok(dir.join(name))
    }

    /// Saves the demos *Run expert* made as `demos-<task>-seed<k>.npz` (natively into the
    /// export folder, atomically: a temporary file, then renamed; on the web as a download).
    pub fn save_generated_demos(&mut self, seed: u64) {
        let Some(set) = self.demos.set.clone() else { return };
        let name = Self::export_name(&format!("demos-{}-seed{seed}", set.task), "npz");
        let bytes = set.to_npz_bytes().map_err(|e| format!("{name}: {e}"));
        self.deliver(&name, bytes);
    }

    fn report_export(&mut self, result: Result<String, String>) {
        match result {
            Ok(done) => self.notify(done, false),
            Err(e) => self.notify(format!("export failed: {e}"), true),
        }
    }

    /// Saves a delivered screenshot as PNG; drives `--screenshot`. The shot waits for its delay
    /// and then for the window to settle: no PIP parse running or policy being read, its
    /// `--pip-steps` taken, no demo file loading (for at most a minute more, so a slow build still gets its shot).
    pub(crate) fn export_logic(&mut self, ctx: &egui::Context) {
        let settled = !self.pip.parsing() && !self.pip.opening() && self.pip.pending_steps == 0 && !self.loading_demos() && !self.compare.reading();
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
        let image = self.screenshot.0.lock().ok().and_then(|mut s| s.take());
        #[cfg(not(target_arch = "wasm32"))]
        if let Some(image) = &image
            && let Some((path, _, _)) = self.autoshot.take()
        {
            match png_bytes(image).and_then(|b| crisp_expert::write_atomically(&path, &b).map_err(|e| e.to_string())) {
                Ok(()) => eprintln!("wrote {}", path.display()),
                Err(e) => eprintln!("screenshot failed: {}: {e}", path.display()),
            }
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        if let Some(image) = image {
            let tab = self.state.tab.label().replace(' ', "-").to_lowercase();
            let name = Self::export_name(&format!("view-{tab}"), "png");
            self.deliver(&name, png_bytes(&image));
        }
    }
}

/// Why the web build offers no `.rrd` export.
const RRD_ON_THE_WEB: &str = ".rrd needs the desktop app: rerun's SDK does not build for the web (MCAP does)";

/// An egui image as the bytes of a PNG file.
pub fn png_bytes(image: &egui::ColorImage) -> Result<Vec<u8>, String> {
    let [w, h] = image.size;
    let rgba: Vec<u8> = image.pixels.iter().flat_map(egui::Color32::to_array).collect();
    let mut bytes = Vec::new();
    image::write_buffer_with_format(&mut std::io::Cursor::new(&mut bytes), &rgba, w as u32, h as u32, image::ExtendedColorType::Rgba8, image::ImageFormat::Png)
        .map_err(|e| format!("PNG: {e}"))?;
    Ok(bytes)
}
