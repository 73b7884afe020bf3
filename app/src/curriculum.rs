//! The Curriculum tab: the subgoals a run proposed and the `D_g` subgoals at each snapshot, a
//! slider over training with the paper's initial / mid / final phases marked, the distribution
//! of subgoal distances per phase, and the non-stationarity distance over time.

use crisp::history::Phase;
use crisp_record::figure::{HISTOGRAM_BINS as BINS, PHASE_RGB, distance_axis, histogram_fractions};
use egui_plot::{Bar, BarChart, Line, Plot, VLine};

use crate::WorkbenchApp;
use crate::scene_view::{Layer, SceneView};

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
    /// A second run drawn beside the first, at the same phase of its training (index into the
    /// runs); `None` for one run with its histograms.
    pub beside: Option<usize>,
    /// The first run's scene.
    side: CurriculumScene,
    /// The second run's scene.
    side_b: CurriculumScene,
}

/// One scene of the curriculum tab: its view, an environment of the run's task and the scene
/// of the layout last drawn (built once per layout, not every frame).
#[derive(Default)]
struct CurriculumScene {
    view: SceneView,
    env: Option<(crisp_env::TaskKind, Box<dyn crisp_env::Env>)>,
    scene: Option<((crisp_env::TaskKind, u64), crisp_env::Scene)>,
    /// The view asked for before the first draw (which picks the task's usual view).
    requested: Option<crate::scene_view::ViewChoice>,
}

/// What one curriculum scene shows.
struct Shown<'a> {
    task: crisp_env::TaskKind,
    snap: &'a crisp::trainer::CurriculumSnapshot,
    episode: usize,
    show_d_g: bool,
    d_g_layout: u64,
}

impl CurriculumScene {
    /// The subgoal metric of the task drawn (L2 before anything is drawn).
    fn metric(&self) -> crisp_env::GoalMetric {
        self.env.as_ref().map_or(crisp_env::GoalMetric::L2, |(_, env)| env.spec().subgoal_metric.clone())
    }

    /// Draws the episode's layout (or the demo layout's `D_g`) with its subgoals in `size`.
    fn show(&mut self, ui: &mut egui::Ui, shown: &Shown<'_>, size: egui::Vec2) {
        let Shown { task, snap, episode, show_d_g, d_g_layout } = *shown;
        let layout = if show_d_g { d_g_layout } else { snap.proposed.get(episode).map_or(crisp_env::Split::Test.range().start, |p| p.0) };
        if self.env.as_ref().is_none_or(|(t, _)| *t != task) {
            self.env = Some((task, task.make()));
            self.view = SceneView::for_task(task);
            if let Some(v) = self.requested.take() {
                v.apply(&mut self.view);
            }
        }
        if self.scene.as_ref().is_none_or(|(key, _)| *key != (task, layout))
            && let Some((_, env)) = self.env.as_mut()
        {
            env.reset(layout);
            self.scene = Some(((task, layout), env.scene()));
        }
        let Some((_, scene)) = &self.scene else { return };
        let (_, marks) = crisp_record::figure::curriculum_marks(task, snap, episode, show_d_g, d_g_layout);
        let layers: Vec<Layer> = marks.iter().map(Layer::from).collect();
        self.view.show(ui, size, scene, &layers);
    }
}

/// The snapshot of `history` that matches snapshot `shown` of `reference` (`reference_epochs`
/// long): the same phase where `shown` is a phase's snapshot, else the one nearest the same
/// fraction of training. Two runs of different lengths are compared where each stands.
pub fn matching_snapshot(reference: &crisp::history::RunHistory, reference_epochs: usize, shown: usize, history: &crisp::history::RunHistory, epochs: usize) -> Option<usize> {
    if history.snapshots.is_empty() {
        return None;
    }
    if let Some(&phase) = Phase::ALL.iter().find(|&&p| reference.phase_index(p, reference_epochs) == Some(shown))
        && let Some(i) = history.phase_index(phase, epochs)
    {
        return Some(i);
    }
    let fraction = reference.snapshots.get(shown).map_or(0.0, |s| s.epoch as f64 / reference_epochs.max(1) as f64);
    (0..history.snapshots.len()).min_by(|&a, &b| {
        let d = |i: usize| (history.snapshots[i].epoch as f64 / epochs.max(1) as f64 - fraction).abs();
        d(a).total_cmp(&d(b))
    })
}

/// The non-stationarity curve's colour.
const NONSTATIONARITY: egui::Color32 = egui::Color32::from_rgb(0x3c, 0xc8, 0x5a);

const PHASE_COLORS: [egui::Color32; 3] = [
    egui::Color32::from_rgb(PHASE_RGB[0][0], PHASE_RGB[0][1], PHASE_RGB[0][2]),
    egui::Color32::from_rgb(PHASE_RGB[1][0], PHASE_RGB[1][1], PHASE_RGB[1][2]),
    egui::Color32::from_rgb(PHASE_RGB[2][0], PHASE_RGB[2][1], PHASE_RGB[2][2]),
];

/// A histogram of `values` over `bins` equal bins in `[0, max]`, as bars offset by `shift`
/// within each bin.
fn histogram(name: &str, values: &[f32], max: f32, bins: usize, shift: f64, color: egui::Color32) -> BarChart {
    let width = f64::from(max) / bins.max(1) as f64;
    let bars = histogram_fractions(values, max, bins).into_iter().enumerate().map(|(i, f)| Bar::new((i as f64 + 0.2 + shift) * width, f).width(width * 0.28)).collect();
    BarChart::new(name, bars).color(color)
}

impl CurriculumPanel {
    /// Opens both curriculum scenes in `view`.
    pub fn set_view(&mut self, view: crate::scene_view::ViewChoice) {
        for side in [&mut self.side, &mut self.side_b] {
            view.apply(&mut side.view);
            side.requested = Some(view);
        }
    }
}

impl WorkbenchApp {
    /// The curriculum tab's histograms as a figure (the Export menu's *Curriculum histograms*):
    /// the shown run's subgoal steps per phase, proposed and `D_g`, with a name stem for the
    /// file.
    pub(crate) fn curriculum_figure(&self) -> Result<(String, crisp_record::figure::Figure), String> {
        let run =
            self.runs.list.get(self.curriculum.run).filter(|r| !r.history.snapshots.is_empty()).ok_or("no curriculum: no run with snapshots is shown in the Curriculum tab")?;
        let epochs = run.config.budget.epochs.max(run.history.metrics.last().map_or(0, |m| m.epoch));
        let figure = crisp_record::figure::curriculum_histograms(&run.name, &run.history, epochs, run.config.task.name).map_err(|e| e.to_string())?;
        Ok((run.name.clone(), figure))
    }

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
            let mut beside = self.curriculum.beside.is_some();
            if ui.checkbox(&mut beside, "beside it").on_hover_text("a second run's curriculum at the same phase of its training").changed() {
                self.curriculum.beside = beside.then(|| with_snapshots.iter().copied().find(|&i| i != self.curriculum.run).unwrap_or(self.curriculum.run));
            }
            if let Some(b) = &mut self.curriculum.beside {
                if !with_snapshots.contains(b) {
                    *b = self.curriculum.run;
                }
                egui::ComboBox::from_id_salt("curriculum-run-beside").selected_text(self.runs.list[*b].name.clone()).show_ui(ui, |ui| {
                    for &i in &with_snapshots {
                        ui.selectable_value(b, i, &self.runs.list[i].name);
                    }
                });
            }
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
        let caption = "blue: proposed subgoals (numbered), pink: states the primitive reached, red: subgoal-to-reached gap, purple: D_g subgoals of this layout";
        let shown = Shown { task: run.config.task.name, snap: &snap, episode: self.curriculum.episode, show_d_g: self.curriculum.show_d_g, d_g_layout: self.curriculum.d_g_layout };
        if let Some(b) = self.curriculum.beside {
            // Two runs side by side, each at the same phase of its own training.
            let other = &self.runs.list[b];
            let b_epochs = other.config.budget.epochs.max(other.history.metrics.last().map_or(0, |m| m.epoch));
            let Some(k) = matching_snapshot(history, epochs, self.curriculum.snapshot, &other.history, b_epochs) else { return };
            let snap_b = &other.history.snapshots[k];
            let shown_b = Shown { task: other.config.task.name, snap: snap_b, ..shown };
            let w = ((avail.x - 12.0) * 0.5).max(200.0);
            let h = (ui.available_height() - 50.0).max(200.0);
            ui.horizontal_top(|ui| {
                for (side, name, s, epoch) in [(&mut self.curriculum.side, &run.name, &shown, snap.epoch), (&mut self.curriculum.side_b, &other.name, &shown_b, snap_b.epoch)] {
                    ui.vertical(|ui| {
                        ui.set_width(w);
                        ui.label(egui::RichText::new(format!("{name} · epoch {epoch}")).strong());
                        side.show(ui, s, egui::vec2(w, h));
                    });
                }
            });
            ui.small(caption);
            return;
        }
        let scene_w = (avail.x * 0.5).max(250.0);
        ui.horizontal_top(|ui| {
            // Left: the scene of the episode's layout with its subgoals.
            ui.vertical(|ui| {
                ui.set_width(scene_w);
                let h = (ui.available_height() - 30.0).max(200.0);
                self.curriculum.side.show(ui, &shown, egui::vec2(scene_w, h));
                ui.small(caption);
            });
            // Right: distances per phase and non-stationarity over training.
            ui.vertical(|ui| {
                let h = ((ui.available_height() - 60.0) / 3.0).max(110.0);
                let metric = self.curriculum.side.metric();
                let per_phase: Vec<(Phase, Vec<f32>, Vec<f32>)> =
                    crisp_record::figure::phase_distances(history, epochs, &metric).into_iter().map(|(p, _, a, b)| (p, a, b)).collect();
                let task = self.curriculum.side.env.as_ref().map(|(t, _)| *t);
                let unit = distance_axis(task, &metric);
                let max = per_phase.iter().flat_map(|(_, a, b)| a.iter().chain(b)).copied().fold(0.05f32, f32::max);
                let phase_legend: Vec<(String, egui::Color32)> = per_phase.iter().enumerate().map(|(k, (phase, _, _))| (phase.name().to_owned(), PHASE_COLORS[k])).collect();
                ui.label("Proposed subgoal step (distance from the previous reached state), fraction per bin");
                crate::training::legend_above(ui, &phase_legend);
                crate::training::ticked(Plot::new("proposed-distances")).height(h).x_axis_label(unit).show(ui, |p| {
                    for (k, (phase, d, _)) in per_phase.iter().enumerate() {
                        p.bar_chart(histogram(phase.name(), d, max, BINS, k as f64 * 0.3, PHASE_COLORS[k]));
                    }
                });
                ui.label("D_g subgoal step (distance between consecutive D_g subgoals)");
                crate::training::legend_above(ui, &phase_legend);
                crate::training::ticked(Plot::new("dg-distances")).height(h).x_axis_label(unit).show(ui, |p| {
                    for (k, (phase, _, d)) in per_phase.iter().enumerate() {
                        p.bar_chart(histogram(phase.name(), d, max, BINS, k as f64 * 0.3, PHASE_COLORS[k]));
                    }
                });
                ui.label("Non-stationarity: mean distance between subgoal and reached state");
                let current_epoch = snap.epoch as f64;
                let mut marks = vec![("non-stationarity".to_owned(), NONSTATIONARITY)];
                marks.extend(phases.iter().enumerate().map(|(k, (phase, _))| (phase.name().to_owned(), PHASE_COLORS[k])));
                marks.push(("shown".to_owned(), egui::Color32::GRAY));
                crate::training::legend_above(ui, &marks);
                crate::training::ticked(Plot::new("nonstationarity")).height(h).include_y(0.0).x_axis_label("epoch").show(ui, |p| {
                    p.line(Line::new("non-stationarity", history.nonstationarity_curve()).color(NONSTATIONARITY));
                    for (k, &(phase, i)) in phases.iter().enumerate() {
                        p.vline(VLine::new(phase.name(), history.snapshots[i].epoch as f64).color(PHASE_COLORS[k]));
                    }
                    p.vline(VLine::new("shown", current_epoch).color(egui::Color32::GRAY));
                });
            });
        });
    }
}
