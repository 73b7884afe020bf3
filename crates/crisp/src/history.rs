//! A run's history: its metrics per epoch and its curriculum snapshots, in memory and as
//! `history.jsonl` (one JSON object per epoch), so that a run trained from the CLI can be opened
//! in the workbench's curriculum and training panels afterwards.
//!
//! The curriculum phases are the paper's (Figure "Subgoal curriculum", the non-stationarity
//! figure): **initial** = the first snapshot, **mid** = the one nearest half the run's
//! configured epochs, **final** = the last one.

use crisp_env::GoalMetric;

use crate::trainer::{CurriculumSnapshot, EpochMetrics, EpochReport};

/// One line of `history.jsonl`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HistoryLine {
    /// The epoch's metrics.
    pub metrics: EpochMetrics,
    /// Its curriculum snapshot, when it took one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snapshot: Option<CurriculumSnapshot>,
}

impl HistoryLine {
    /// The line of an epoch report (no trailing newline).
    pub fn of(report: &EpochReport) -> String {
        let line = HistoryLine { metrics: report.metrics.clone(), snapshot: report.snapshot.clone() };
        serde_json::to_string(&line).unwrap_or_default()
    }
}

/// The three phases of the paper's curriculum figure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// When training begins.
    Initial,
    /// Half-way.
    Mid,
    /// When training ends (the latest snapshot of a run still going).
    Final,
}

impl Phase {
    /// All three, in order.
    pub const ALL: [Phase; 3] = [Phase::Initial, Phase::Mid, Phase::Final];

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Initial => "initial",
            Phase::Mid => "mid",
            Phase::Final => "final",
        }
    }
}

/// Metrics and curriculum snapshots of one run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunHistory {
    /// Per epoch, in order.
    pub metrics: Vec<EpochMetrics>,
    /// The snapshots, in order of epoch.
    pub snapshots: Vec<CurriculumSnapshot>,
}

impl RunHistory {
    /// Adds an epoch.
    pub fn push(&mut self, report: &EpochReport) {
        self.metrics.push(report.metrics.clone());
        if let Some(s) = &report.snapshot {
            self.snapshots.push(s.clone());
        }
    }

    /// Reads `history.jsonl` text; errors name `name` and the line.
    pub fn from_jsonl(name: &str, text: &str) -> Result<Self, String> {
        let mut h = Self::default();
        for (i, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let l: HistoryLine = serde_json::from_str(line).map_err(|e| format!("{name}: line {}: {e}", i + 1))?;
            if let Some(last) = h.metrics.last()
                && l.metrics.epoch <= last.epoch
            {
                return Err(format!("{name}: line {}: epoch {} after epoch {}", i + 1, l.metrics.epoch, last.epoch));
            }
            h.metrics.push(l.metrics);
            h.snapshots.extend(l.snapshot);
        }
        Ok(h)
    }

    /// The snapshot index of each phase for a run of `epochs` configured epochs (`None` without
    /// snapshots).
    pub fn phase_index(&self, phase: Phase, epochs: usize) -> Option<usize> {
        let n = self.snapshots.len();
        if n == 0 {
            return None;
        }
        Some(match phase {
            Phase::Initial => 0,
            Phase::Final => n - 1,
            Phase::Mid => {
                let half = epochs / 2;
                (0..n).min_by_key(|&i| self.snapshots[i].epoch.abs_diff(half)).unwrap_or(0)
            }
        })
    }

    /// `[epoch, value]` for every epoch where `value` gives one (for plots).
    pub fn curve(&self, value: impl Fn(&EpochMetrics) -> Option<f32>) -> Vec<[f64; 2]> {
        self.metrics.iter().filter_map(|m| Some([m.epoch as f64, f64::from(value(m)?)])).collect()
    }

    /// The epochs with a test success rate, and the rate.
    pub fn success_curve(&self) -> Vec<[f64; 2]> {
        self.curve(|m| m.test_success)
    }

    /// The non-stationarity distance over epochs.
    pub fn nonstationarity_curve(&self) -> Vec<[f64; 2]> {
        self.curve(|m| m.nonstationarity)
    }
}

/// How far each proposed subgoal reaches: the distance from the state it was issued in (the
/// state the primitive reached for the previous subgoal, or the episode's first reached state
/// for the first one; the first is skipped when unknown) to the subgoal, under the task's
/// subgoal metric (`EnvSpec::subgoal_metric`: metres on most tasks, the scaled per-element
/// distance on the kitchen). Per snapshot.
pub fn proposed_subgoal_distances(snapshot: &CurriculumSnapshot, metric: &GoalMetric) -> Vec<f32> {
    let mut out = Vec::new();
    for (_, subgoals, reached) in &snapshot.proposed {
        for k in 1..subgoals.len().min(reached.len() + 1) {
            out.push(metric.distance(&reached[k - 1], &subgoals[k]));
        }
    }
    out
}

/// The distances between consecutive `D_g` subgoals of the same layout (the step each
/// segment of the parsed demos takes), under the task's subgoal metric.
pub fn d_g_subgoal_distances(snapshot: &CurriculumSnapshot, metric: &GoalMetric) -> Vec<f32> {
    snapshot.d_g.windows(2).filter(|w| w[0].0 == w[1].0).map(|w| metric.distance(&w[0].1, &w[1].1)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(epoch: usize, snap: bool) -> EpochReport {
        EpochReport {
            metrics: EpochMetrics { epoch, test_success: snap.then_some(0.5), ..EpochMetrics::default() },
            snapshot: snap.then(|| CurriculumSnapshot {
                epoch,
                proposed: vec![(3, vec![vec![0.0, 0.0, 0.4], vec![0.3, 0.4, 0.4]], vec![vec![0.0, 0.0, 0.4], vec![0.3, 0.0, 0.4]])],
                d_g: vec![(3, vec![0.0, 0.0, 0.4]), (3, vec![0.0, 0.5, 0.4]), (4, vec![1.0, 1.0, 0.4])],
            }),
            pip: None,
            profile: crate::trainer::EpochProfile::default(),
        }
    }

    #[test]
    fn jsonl_round_trip_and_phases() {
        let mut h = RunHistory::default();
        let mut text = String::new();
        for e in 1..=10 {
            let r = report(e, e % 3 == 0);
            h.push(&r);
            text.push_str(&HistoryLine::of(&r));
            text.push('\n');
        }
        let back = RunHistory::from_jsonl("h.jsonl", &text).expect("parses");
        assert_eq!(back, h);
        assert_eq!(h.snapshots.iter().map(|s| s.epoch).collect::<Vec<_>>(), vec![3, 6, 9]);
        assert_eq!(h.phase_index(Phase::Initial, 10), Some(0));
        assert_eq!(h.phase_index(Phase::Mid, 10), Some(1), "epoch 6 is nearest 5 after epoch 3? |6-5| = 1 < |3-5| = 2");
        assert_eq!(h.phase_index(Phase::Final, 10), Some(2));
        assert_eq!(h.success_curve(), vec![[3.0, 0.5], [6.0, 0.5], [9.0, 0.5]]);
    }

    #[test]
    fn bad_lines_name_the_file_and_line() {
        let good = HistoryLine::of(&report(1, false));
        let e = RunHistory::from_jsonl("run/history.jsonl", &format!("{good}\n{{not json\n")).expect_err("bad");
        assert!(e.starts_with("run/history.jsonl: line 2:"), "{e}");
        let e = RunHistory::from_jsonl("h", &format!("{good}\n{good}\n")).expect_err("repeated epoch");
        assert!(e.contains("line 2"), "{e}");
    }

    #[test]
    fn subgoal_distances() {
        let s = report(3, true).snapshot.expect("snapshot");
        // Second subgoal (0.3, 0.4) from the first reached state (0, 0): 0.5.
        assert_eq!(proposed_subgoal_distances(&s, &GoalMetric::L2), vec![0.5]);
        // D_g: one pair in layout 3 (0.5 apart); the layout-4 subgoal starts a new demo.
        assert_eq!(d_g_subgoal_distances(&s, &GoalMetric::L2), vec![0.5]);
        // Under a per-element metric that sees only the first value (scaled by 2): the second
        // subgoal is 0.3 away in x (0.6 scaled), the D_g pair 0 apart in x.
        let x_only = GoalMetric::Elements(vec![crisp_env::MetricElement { indices: vec![0], scale: 2.0 }]);
        assert_eq!(proposed_subgoal_distances(&s, &x_only), vec![0.6]);
        assert_eq!(d_g_subgoal_distances(&s, &x_only), vec![0.0]);
    }
}
