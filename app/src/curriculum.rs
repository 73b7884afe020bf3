//! The Curriculum tab: the subgoals a run proposed and the `D_g` subgoals at each snapshot, a
//! slider over training with the paper's initial / mid / final phases marked, the distribution
//! of subgoal distances per phase, and the non-stationarity distance over time.

use crisp::history::{Phase, d_g_subgoal_distances, proposed_subgoal_distances};
use egui_plot::{Bar, BarChart, Line, Plot, VLine};

use crate::WorkbenchApp;
use crate::scene_view::{Layer, SceneView, colors, xyz};

/// State of the curriculum tab.
#[derive(Default)]
pub struct CurriculumPanel {
    /// The run shown (index into the runs).
    pub run: usize,
    /// The snapshot shown.
    pub snapshot: usize,
    /// The evaluation episode (of the snapshot) drawn on the scene.
    pub episode: usize,
    /// Draw the `D_g` subgoals of a demo layout instead of an evaluation episode (demos live
    /// on the training layouts, evaluation on the test layouts).
    pub show_d_g: bool,
    /// The demo layout whose `D_g` subgoals are drawn.
    pub d_g_layout: u64,
    view: SceneView,
    /// An environment of the shown run's task, for drawing its layouts.
    env: Option<(crisp_env::TaskKind, Box<dyn crisp_env::Env>)>,
}

const PHASE_COLORS: [egui::Color32; 3] = [egui::Color32::from_rgb(0x6a, 0xa8, 0xff), egui::Color32::from_rgb(0xf0, 0xa0, 0x28), egui::Color32::from_rgb(0xe0, 0x50, 0x80)];

/// The fraction of `values` in each of `bins` equal bins of `[0, max]`; values at or past `max`
/// count in the last bin, negative ones in the first. The view model of the distance histogram.
pub fn histogram_fractions(values: &[f32], max: f32, bins: usize) -> Vec<f64> {
    let bins = bins.max(1);
    let mut counts = vec![0usize; bins];
    for &v in values.iter().filter(|v| v.is_finite()) {
        let b = if max > 0.0 { ((v / max) * bins as f32).floor().max(0.0) as usize } else { 0 };
        counts[b.min(bins - 1)] += 1;
    }
    let n = values.len().max(1) as f64;
    counts.iter().map(|&c| c as f64 / n).collect()
}

/// A histogram of `values` over `bins` equal bins in `[0, max]`, as bars offset by `shift`
/// within each bin.
fn histogram(name: &str, values: &[f32], max: f32, bins: usize, shift: f64, color: egui::Color32) -> BarChart {
    let width = f64::from(max) / bins.max(1) as f64;
    let bars = histogram_fractions(values, max, bins).into_iter().enumerate().map(|(i, f)| Bar::new((i as f64 + 0.2 + shift) * width, f).width(width * 0.28)).collect();
    BarChart::new(name, bars).color(color)
}

impl WorkbenchApp {
    /// The curriculum tab's state (tests move it).
    pub fn curriculum_mut(&mut self) -> &mut CurriculumPanel {
        &mut self.curriculum
    }

    pub(crate) fn curriculum_ui(&mut self, ui: &mut egui::Ui) {
        let with_snapshots: Vec<usize> = (0..self.runs.list.len()).filter(|&i| !self.runs.list[i].history.snapshots.is_empty()).collect();
        if with_snapshots.is_empty() {
            ui.label("No curriculum yet: start a run in the Training tab (snapshots come at every evaluation and PIP rebuild), or drop a run's history.jsonl here.");
            return;
        }
        if !with_snapshots.contains(&self.curriculum.run) {
            self.curriculum.run = with_snapshots[0];
        }
        ui.horizontal(|ui| {
            let l = ui.label("Run");
            let current = self.runs.list[self.curriculum.run].name.clone();
            egui::ComboBox::from_id_salt("curriculum-run")
                .selected_text(current)
                .show_ui(ui, |ui| {
                    for &i in &with_snapshots {
                        ui.selectable_value(&mut self.curriculum.run, i, &self.runs.list[i].name);
                    }
                })
                .response
                .labelled_by(l.id);
        });
        let run = &self.runs.list[self.curriculum.run];
        let history = &run.history;
        let epochs = run.config.budget.epochs.max(history.metrics.last().map_or(0, |m| m.epoch));
        let n = history.snapshots.len();
        self.curriculum.snapshot = self.curriculum.snapshot.min(n - 1);
        let phases: Vec<(Phase, usize)> = Phase::ALL.iter().filter_map(|&p| Some((p, history.phase_index(p, epochs)?))).collect();

        ui.horizontal(|ui| {
            let mut s = self.curriculum.snapshot;
            ui.add(egui::Slider::new(&mut s, 0..=n - 1).text("snapshot").custom_formatter(|v, _| format!("epoch {}", history.snapshots[(v as usize).min(n - 1)].epoch)));
            for &(phase, i) in &phases {
                if ui.selectable_label(self.curriculum.snapshot == i, format!("{} (epoch {})", phase.name(), history.snapshots[i].epoch)).clicked() {
                    s = i;
                }
            }
            if s != self.curriculum.snapshot {
                self.curriculum.snapshot = s;
                self.curriculum.episode = 0;
            }
        });
        let snap = history.snapshots[self.curriculum.snapshot].clone();
        let episodes = snap.proposed.len();
        let mut d_g_layouts: Vec<u64> = snap.d_g.iter().map(|(l, _)| *l).collect();
        d_g_layouts.dedup();
        ui.horizontal(|ui| {
            ui.selectable_value(&mut self.curriculum.show_d_g, false, "evaluation episodes");
            ui.selectable_value(&mut self.curriculum.show_d_g, true, "D_g on demo layouts");
            if self.curriculum.show_d_g && !d_g_layouts.is_empty() {
                let mut k = d_g_layouts.iter().position(|&l| l == self.curriculum.d_g_layout).unwrap_or(0);
                ui.add(
                    egui::Slider::new(&mut k, 0..=d_g_layouts.len() - 1)
                        .text("demo layout")
                        .custom_formatter(|v, _| format!("layout {}", d_g_layouts[(v as usize).min(d_g_layouts.len() - 1)])),
                );
                self.curriculum.d_g_layout = d_g_layouts[k];
            } else if episodes > 0 {
                let mut e = self.curriculum.episode.min(episodes - 1);
                ui.add(
                    egui::Slider::new(&mut e, 0..=episodes - 1)
                        .text("evaluation episode")
                        .custom_formatter(|v, _| format!("layout {}", snap.proposed[(v as usize).min(episodes - 1)].0)),
                );
                self.curriculum.episode = e;
            }
            ui.label(format!("{} proposed subgoal sequences, {} D_g subgoals", episodes, snap.d_g.len()));
        });

        let avail = ui.available_size();
        let scene_w = (avail.x * 0.5).max(250.0);
        ui.horizontal_top(|ui| {
            // Left: the scene of the episode's layout with its subgoals.
            ui.vertical(|ui| {
                ui.set_width(scene_w);
                let layout = if self.curriculum.show_d_g {
                    self.curriculum.d_g_layout
                } else {
                    snap.proposed.get(self.curriculum.episode).map_or(crisp_env::Split::Test.range().start, |p| p.0)
                };
                let task = run.config.task.name;
                if self.curriculum.env.as_ref().is_none_or(|(t, _)| *t != task) {
                    self.curriculum.env = Some((task, task.make()));
                    self.curriculum.view = SceneView::for_task(task);
                }
                let scene = self.curriculum.env.as_mut().map(|(_, env)| {
                    env.reset(layout);
                    env.scene()
                });
                let Some(scene) = scene else { return };
                let mut layers = Vec::new();
                let d_g: Vec<[f32; 3]> = snap.d_g.iter().filter(|(l, _)| *l == layout).map(|(_, g)| xyz(task, g)).collect();
                let d_g_path = Layer::Path { points: d_g.clone(), color: colors::DG.gamma_multiply(0.5), width: 1.0 };
                layers.push(Layer::Dots { points: d_g, color: colors::DG, radius: 0.01 });
                if self.curriculum.show_d_g {
                    layers.push(d_g_path);
                } else if let Some((_, subgoals, reached)) = snap.proposed.get(self.curriculum.episode) {
                    let sg: Vec<[f32; 3]> = subgoals.iter().map(|g| xyz(task, g)).collect();
                    let rs: Vec<[f32; 3]> = reached.iter().map(|g| xyz(task, g)).collect();
                    layers.push(Layer::Path { points: rs.clone(), color: colors::PATH, width: 2.0 });
                    layers.push(Layer::Links { pairs: sg.iter().copied().zip(rs.iter().copied()).collect(), color: colors::MISSED.gamma_multiply(0.6), width: 1.0 });
                    layers.push(Layer::Dots { points: sg.clone(), color: colors::SUBGOAL, radius: 0.01 });
                    // Rope subgoals are whole configurations: draw each as its chain.
                    for g in subgoals {
                        if let Some(points) = crate::scene_view::chain(task, g) {
                            layers.push(Layer::Path { points, color: colors::SUBGOAL.gamma_multiply(0.5), width: 1.5 });
                        }
                    }
                    for (i, p) in sg.iter().enumerate() {
                        layers.push(Layer::Label { at: *p, text: format!("{}", i + 1), color: colors::SUBGOAL });
                    }
                }
                let h = (ui.available_height() - 30.0).max(200.0);
                let mut view = std::mem::take(&mut self.curriculum.view);
                view.show(ui, egui::vec2(scene_w, h), &scene, &layers);
                self.curriculum.view = view;
                ui.small("blue: proposed subgoals (numbered), pink: states the primitive reached, red: subgoal-to-reached gap, purple: D_g subgoals of this layout");
            });
            // Right: distances per phase and non-stationarity over training.
            ui.vertical(|ui| {
                let h = ((ui.available_height() - 60.0) / 3.0).max(110.0);
                // The task's subgoal metric: metres on most tasks, the scaled per-element
                // distance on the kitchen (where angles and metres mix).
                let metric = self.curriculum.env.as_ref().map_or(crisp_env::GoalMetric::L2, |(_, env)| env.spec().subgoal_metric.clone());
                let per_phase: Vec<(Phase, Vec<f32>, Vec<f32>)> =
                    phases.iter().map(|&(p, i)| (p, proposed_subgoal_distances(&history.snapshots[i], &metric), d_g_subgoal_distances(&history.snapshots[i], &metric))).collect();
                let task = self.curriculum.env.as_ref().map(|(t, _)| *t);
                let l2 = metric == crisp_env::GoalMetric::L2;
                let unit = match task.map(crisp_env::TaskKind::distance_unit) {
                    Some("rad") if l2 => "radians (L2 over the hinge angles)",
                    Some("rad") => "radians (largest element distance)",
                    _ if l2 => "metres",
                    _ => "subgoal metric (largest scaled element distance)",
                };
                let max = per_phase.iter().flat_map(|(_, a, b)| a.iter().chain(b)).copied().fold(0.05f32, f32::max);
                ui.label("Proposed subgoal step (distance from the previous reached state), fraction per bin");
                Plot::new("proposed-distances").height(h).legend(crate::training::legend()).x_axis_label(unit).show(ui, |p| {
                    for (k, (phase, d, _)) in per_phase.iter().enumerate() {
                        p.bar_chart(histogram(phase.name(), d, max, 12, k as f64 * 0.3, PHASE_COLORS[k]));
                    }
                });
                ui.label("D_g subgoal step (distance between consecutive D_g subgoals)");
                Plot::new("dg-distances").height(h).legend(crate::training::legend()).x_axis_label(unit).show(ui, |p| {
                    for (k, (phase, _, d)) in per_phase.iter().enumerate() {
                        p.bar_chart(histogram(phase.name(), d, max, 12, k as f64 * 0.3, PHASE_COLORS[k]));
                    }
                });
                ui.label("Non-stationarity: mean distance between subgoal and reached state");
                let current_epoch = snap.epoch as f64;
                Plot::new("nonstationarity").height(h).include_y(0.0).legend(crate::training::legend()).x_axis_label("epoch").show(ui, |p| {
                    p.line(Line::new("non-stationarity", history.nonstationarity_curve()));
                    for (k, &(phase, i)) in phases.iter().enumerate() {
                        p.vline(VLine::new(phase.name(), history.snapshots[i].epoch as f64).color(PHASE_COLORS[k]));
                    }
                    p.vline(VLine::new("shown", current_epoch).color(egui::Color32::GRAY));
                });
            });
        });
    }
}

#[cfg(test)]
mod tests {
    use super::histogram_fractions;

    #[test]
    fn histogram_fractions_bin_each_value_once_and_clamp_the_ends() {
        let f = histogram_fractions(&[0.0, 0.1, 0.5, 0.99, 1.0, 7.0, -0.2, f32::NAN], 1.0, 2);
        // NaN is counted in the total but in no bin, so a broken value shows as a gap.
        assert_eq!(f, vec![3.0 / 8.0, 4.0 / 8.0]);
        assert_eq!(histogram_fractions(&[], 1.0, 3), vec![0.0; 3]);
        assert_eq!(histogram_fractions(&[0.3], 0.0, 2), vec![1.0, 0.0], "a zero range puts everything in the first bin");
    }
}
