//! Exports: the selected run or the PIP stepper's trace as a rerun `.rrd` (native) or as MCAP,
//! the training config as TOML, generated demos as `.npz`, the window as PNG, and one panel as a
//! figure for a paper (SVG, PDF or PNG at a chosen size, light or dark; [`crisp_record::figure`]). Natively files
//! go to the export folder, written to a temporary name, then renamed; on the web they are
//! downloads ([`crate::platform::deliver`]).

use std::sync::{Arc, Mutex};

use crisp::pip::Parsed;

use crate::WorkbenchApp;
use crisp_record::figure::{Figure, Format, Size, Theme};

/// How the Export menu's figures are made (persisted with the app's state).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct FigureSettings {
    /// SVG, PDF or PNG.
    pub format: Format,
    /// Width and height in pixels (the PDF page at 96 per inch).
    pub size: Size,
    /// Light (papers) or dark.
    pub theme: Theme,
}

/// Which panel a figure shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FigurePanel {
    /// The open tab's scene view with its overlays (Scene, PIP stepper, Curriculum).
    Scene,
    /// The curriculum tab's distance histograms per phase.
    Histograms,
    /// Success curves: the compared results folder (mean and band per group), else the runs
    /// shown in the Training tab.
    Success,
}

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
        // Stays open while the figure's format, theme and size are chosen; each export closes it.
        let config = egui::containers::menu::MenuConfig::new().close_behavior(egui::PopupCloseBehavior::CloseOnClickOutside);
        egui::containers::menu::MenuButton::new("Export").config(config).ui(ui, |ui| {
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
            ui.separator();
            self.figure_menu(ui);
            ui.separator();
            if ui.button("Window as PNG").clicked() {
                self.screenshot.request(ui.ctx());
                ui.close();
            }
            if !crate::platform::RRD {
                ui.label(egui::RichText::new(RRD_ON_THE_WEB).weak());
            }
        });
    }

    fn figure_menu(&mut self, ui: &mut egui::Ui) {
        ui.label("Figure for a paper");
        let settings = &mut self.state.figure;
        ui.horizontal(|ui| {
            for f in Format::ALL {
                ui.selectable_value(&mut settings.format, f, f.extension().to_uppercase());
            }
            ui.separator();
            ui.selectable_value(&mut settings.theme, Theme::Light, "light");
            ui.selectable_value(&mut settings.theme, Theme::Dark, "dark");
        });
        ui.horizontal(|ui| {
            let max = crisp_record::figure::MAX_SIDE;
            ui.add(egui::DragValue::new(&mut settings.size.width).range(64..=max).suffix(" px"));
            ui.label("x");
            ui.add(egui::DragValue::new(&mut settings.size.height).range(64..=max).suffix(" px"));
        });
        let has_scene = matches!(self.state.tab, crate::app::Tab::Scene | crate::app::Tab::Pip | crate::app::Tab::Curriculum);
        if ui.add_enabled(has_scene, egui::Button::new("Scene panel")).on_disabled_hover_text("open the Scene, PIP stepper or Curriculum tab").clicked() {
            self.export_figure(FigurePanel::Scene, ui.ctx());
            ui.close();
        }
        if ui.button("Curriculum histograms").clicked() {
            self.export_figure(FigurePanel::Histograms, ui.ctx());
            ui.close();
        }
        if ui.button("Success curves").on_hover_text("the compared results folder (mean and band), else the runs shown").clicked() {
            self.export_figure(FigurePanel::Success, ui.ctx());
            ui.close();
        }
    }

    /// Makes a figure of `panel` with the Export menu's settings and delivers it. The scene's
    /// figure is made by the next scene view drawn (it holds the scene and the overlays): it is
    /// delivered one frame later.
    pub fn export_figure(&mut self, panel: FigurePanel, ctx: &egui::Context) {
        let settings = self.state.figure;
        let ext = settings.format.extension();
        let task = self.task().name();
        match panel {
            FigurePanel::Scene => {
                let tab = self.state.tab;
                let title = match tab {
                    crate::app::Tab::Curriculum => self.export_run_index().map_or_else(|| format!("{task} · curriculum"), |i| format!("{} · curriculum", self.runs.list[i].name)),
                    _ => format!("{task} · {}", tab.label()),
                };
                let name = Self::export_name(&format!("figure-{task}-{}", tab.name()), ext);
                let request = crate::scene_view::FigureRequest { title, name, settings };
                ctx.data_mut(|d| d.insert_temp(egui::Id::unique(crate::scene_view::FIGURE_REQUEST), request));
                ctx.request_repaint();
            }
            FigurePanel::Histograms | FigurePanel::Success => self.export_data_figure(panel, settings.format),
        }
    }

    /// The figures made from data alone (the curriculum histograms, the success curves), in
    /// `format` with the menu's size and theme, delivered at once (the web page's
    /// `crispHandle.export_figure` calls this). The scene panel's goes through
    /// [`Self::export_figure`].
    pub fn export_data_figure(&mut self, panel: FigurePanel, format: Format) {
        let settings = FigureSettings { format, ..self.state.figure };
        let ext = format.extension();
        match panel {
            FigurePanel::Scene => self.report_export(Err("the scene panel's figure is made by its view: use export_figure".into())),
            FigurePanel::Histograms => {
                let made = self.curriculum_figure();
                let name = made.as_ref().map_or_else(|_| format!("figure-curriculum.{ext}"), |(stem, _)| Self::export_name(&format!("figure-curriculum-{stem}"), ext));
                let bytes = made.and_then(|(_, f)| crisp_record::figure::render(&f, settings.format, settings.size, settings.theme).map_err(|e| e.to_string()));
                self.deliver(&name, bytes);
            }
            FigurePanel::Success => {
                let figure = self.compare.figure().unwrap_or_else(|| self.success_figure());
                let name = Self::export_name("figure-success", ext);
                let bytes = figure.and_then(|f| crisp_record::figure::render(&f, settings.format, settings.size, settings.theme).map_err(|e| e.to_string()));
                self.deliver(&name, bytes);
            }
        }
    }

    /// The test success of the runs shown in the Training tab, one line each.
    fn success_figure(&self) -> Result<Figure, String> {
        let runs: Vec<(String, &crisp::history::RunHistory)> = self.runs.list.iter().filter(|r| r.visible).map(|r| (r.name.clone(), &r.history)).collect();
        crisp_record::figure::success_curves(&format!("{} · test success", self.task().name()), &runs).map_err(|e| format!("{e} (or open a results folder to compare)"))
    }

    /// Delivers a scene figure made by a scene view (see [`Self::export_figure`]), or says that
    /// no scene view was drawn to make it.
    fn figure_logic(&mut self, ctx: &egui::Context) {
        if let Some(crate::scene_view::FigureDone(name, bytes)) = crate::scene_view::take_temp(ctx, crate::scene_view::FIGURE_DONE) {
            self.deliver(&name, bytes);
        }
        if crate::scene_view::take_temp::<crate::scene_view::FigureRequest>(ctx, crate::scene_view::FIGURE_REQUEST).is_some() {
            self.report_export(Err("no scene figure: this tab drew no scene (open a demo, a PIP parse or a curriculum)".into()));
        }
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
    /// `--pip-steps` taken, no demo file loading and the demos' replay check done (for at most a
    /// minute more, so a slow build still gets its shot).
    pub(crate) fn export_logic(&mut self, ctx: &egui::Context) {
        self.figure_logic(ctx);
        let settled = !self.pip.parsing() && !self.pip.opening() && self.pip.pending_steps == 0 && !self.loading_demos() && !self.demos_checking() && !self.compare.reading();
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
            if let Some(log) = &self.frame_log {
                match log.write() {
                    Ok(()) => eprintln!("wrote {}", log.path().display()),
                    Err(e) => eprintln!("frame times failed: {e}"),
                }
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
