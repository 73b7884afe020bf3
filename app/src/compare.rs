//! The Training tab's *Compare a results folder* section: a committed benchmark
//! (`docs/results/<name>/`) or a sweep folder, read off the UI thread
//! ([`crisp_sweep::compare`]), drawn as one mean line and a lowest-to-highest-seed band per
//! method and folder, for any column of `metrics.csv`, against epochs or env steps.

use crisp_sweep::compare::{GroupCurve, RunFolder};
use egui_plot::{Line, Plot, Polygon};

use crate::WorkbenchApp;

/// The colour of the `i`-th group ([`crisp_record::figure::SERIES_RGB`], the figures' too).
fn group_rgb(i: usize) -> [u8; 3] {
    crisp_record::figure::SERIES_RGB[i % crisp_record::figure::SERIES_RGB.len()]
}

fn group_color(i: usize) -> egui::Color32 {
    let [r, g, b] = group_rgb(i);
    egui::Color32::from_rgb(r, g, b)
}

/// What a loaded folder holds.
type Loaded = (Vec<RunFolder>, Vec<String>, Vec<GroupCurve>);

/// The section's state.
#[derive(Default)]
pub struct ComparePanel {
    /// The folder typed in.
    pub folder: String,
    /// The column drawn.
    pub column: String,
    /// Against env steps instead of epochs.
    pub by_steps: bool,
    /// The folder's runs, columns and curves of `column`.
    loaded: Option<Loaded>,
    /// Groups switched off in the list beside the plot.
    hidden: std::collections::BTreeSet<String>,
    /// A folder being read: its answer.
    job: Option<crate::platform::BackgroundJob<Result<Loaded, String>>>,
    error: Option<String>,
}

impl std::fmt::Debug for ComparePanel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ComparePanel").field("folder", &self.folder).field("column", &self.column).finish_non_exhaustive()
    }
}

impl ComparePanel {
    /// A one-line summary of what is loaded (`12 runs in 4 groups; test_success`), for the UI
    /// and tests.
    pub fn summary(&self) -> String {
        match (&self.loaded, &self.error) {
            (_, Some(e)) => e.clone(),
            (Some((runs, _, curves)), None) => format!("{} runs in {} groups; {}", runs.len(), curves.len(), self.column),
            (None, None) if self.job.is_some() => "reading…".to_owned(),
            (None, None) => "no folder opened".to_owned(),
        }
    }

    /// The plot as a figure: one mean line and lowest-to-highest-seed band per group shown, in
    /// the plot's colours; `None` when no folder is loaded.
    pub fn figure(&self) -> Option<Result<crisp_record::figure::Figure, String>> {
        let (_, _, curves) = self.loaded.as_ref()?;
        let groups: Vec<crisp_record::figure::BandGroup> =
            curves.iter().enumerate().filter(|(_, c)| !self.hidden.contains(&c.group)).map(|(i, c)| (c.label(), group_rgb(i), c.points(self.by_steps))).collect();
        let folder = self.folder.trim_end_matches('/').rsplit('/').next().unwrap_or(&self.folder);
        let title = format!("{folder} · {} (mean, band from the lowest to the highest seed)", self.column);
        Some(crisp_record::figure::band_curves(&title, if self.by_steps { "env steps" } else { "epoch" }, &self.column, &groups).map_err(|e| e.to_string()))
    }

    /// Whether a folder is being read (tests wait for it).
    pub fn reading(&self) -> bool {
        self.job.is_some()
    }

    /// Reads `folder` (and `column`'s curves, `test_success` by default) off the UI thread.
    pub fn open(&mut self, folder: String, column: Option<String>) {
        let column = column.unwrap_or_else(|| if self.column.is_empty() { "test_success".to_owned() } else { self.column.clone() });
        self.folder.clone_from(&folder);
        self.column.clone_from(&column);
        self.error = None;
        self.job = Some(crate::platform::BackgroundJob::spawn("crisp-open-results", move || {
            let root = std::path::PathBuf::from(&folder);
            let runs = crisp_sweep::compare::find_runs(&root).map_err(|e| e.to_string())?;
            if runs.is_empty() {
                return Err(format!("{folder}: no run folders (<method>-seed<k>/metrics.csv) inside"));
            }
            let columns = crisp_sweep::compare::columns(&runs).map_err(|e| e.to_string())?;
            let curves = crisp_sweep::compare::curves(&runs, &column).map_err(|e| e.to_string())?;
            Ok((runs, columns, curves))
        }));
    }

    /// Picks up a finished read.
    pub fn logic(&mut self, ctx: &egui::Context) {
        let Some(job) = &mut self.job else { return };
        match job.poll(web_time::Duration::from_millis(12)) {
            Some(answer) => {
                self.job = None;
                match answer.and_then(|a| a) {
                    Ok(loaded) => self.loaded = Some(loaded),
                    Err(e) => self.error = Some(e),
                }
            }
            None => ctx.request_repaint_after(web_time::Duration::from_millis(30)),
        }
    }
}

impl WorkbenchApp {
    pub(crate) fn compare_ui(&mut self, ui: &mut egui::Ui) {
        let panel = &mut self.compare;
        egui::CollapsingHeader::new("Compare a results folder").id_salt("compare").default_open(!panel.folder.is_empty()).show(ui, |ui| {
            let mut reopen = None;
            ui.horizontal(|ui| {
                let l = ui.label("Folder");
                ui.text_edit_singleline(&mut panel.folder).labelled_by(l.id).on_hover_text("docs/results/<name>/ or a sweep folder: every <method>-seed<k>/metrics.csv inside");
                if ui.add_enabled(crate::platform::RRD, egui::Button::new("Open results folder")).on_disabled_hover_text("the web build has no file system").clicked() {
                    reopen = Some(None);
                }
            });
            if let Some((_, columns, _)) = &panel.loaded {
                ui.horizontal(|ui| {
                    let l = ui.label("Column");
                    let mut column = panel.column.clone();
                    egui::ComboBox::from_id_salt("compare-column")
                        .selected_text(&column)
                        .show_ui(ui, |ui| {
                            for c in columns {
                                ui.selectable_value(&mut column, c.clone(), c);
                            }
                        })
                        .response
                        .labelled_by(l.id);
                    if column != panel.column {
                        reopen = Some(Some(column));
                    }
                    ui.checkbox(&mut panel.by_steps, "against env steps");
                });
            }
            ui.label(egui::RichText::new(panel.summary()).weak());
            if let Some(column) = reopen {
                let folder = panel.folder.clone();
                panel.open(folder, column);
            }
            let Some((_, _, curves)) = &panel.loaded else { return };
            let by_steps = panel.by_steps;
            let x = |b: &crisp_sweep::compare::Band| if by_steps { b.env_steps } else { b.epoch as f64 };
            let hidden = &mut panel.hidden;
            // The list of groups sits beside the plot, not over its data: a colour, a switch and
            // the seed count per group.
            ui.horizontal_top(|ui| {
                let list_width = 260.0_f32.min(ui.available_width() * 0.4);
                let plot_width = ui.available_width() - list_width - 16.0;
                crate::training::ticked(Plot::new("compare-plot"))
                    .height(260.0)
                    .width(plot_width.max(120.0))
                    .x_axis_label(if by_steps { "env steps" } else { "epoch" })
                    .y_axis_label(panel.column.clone())
                    .show(ui, |p| {
                        for (i, c) in curves.iter().enumerate() {
                            if hidden.contains(&c.group) {
                                continue;
                            }
                            let color = group_color(i);
                            if c.seeds > 1 {
                                let mut ring: Vec<[f64; 2]> = c.bands.iter().map(|b| [x(b), b.high]).collect();
                                ring.extend(c.bands.iter().rev().map(|b| [x(b), b.low]));
                                p.polygon(Polygon::new(c.group.clone(), ring).fill_color(color.gamma_multiply(0.18)).stroke(egui::Stroke::NONE));
                            }
                            p.line(Line::new(c.group.clone(), c.bands.iter().map(|b| [x(b), b.mean]).collect::<Vec<_>>()).color(color).width(1.5));
                        }
                    });
                ui.allocate_ui_with_layout(egui::vec2(list_width, 260.0), egui::Layout::top_down(egui::Align::Min), |ui| {
                    egui::ScrollArea::vertical().id_salt("compare-groups").max_height(260.0).auto_shrink([false, true]).show(ui, |ui| {
                        for (i, c) in curves.iter().enumerate() {
                            let mut on = !hidden.contains(&c.group);
                            ui.horizontal(|ui| {
                                let (dot, _) = ui.allocate_exact_size(egui::vec2(10.0, 10.0), egui::Sense::hover());
                                ui.painter().circle_filled(dot.center(), 4.0, group_color(i));
                                if ui.checkbox(&mut on, format!("{} ({})", c.group, c.seeds)).changed() {
                                    if on {
                                        hidden.remove(&c.group);
                                    } else {
                                        hidden.insert(c.group.clone());
                                    }
                                }
                            });
                        }
                    });
                });
            });
        });
    }
}
