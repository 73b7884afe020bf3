//! `--frame-times FILE.json`: every frame's CPU time and the wall time between frame starts,
//! after the warm-up, written as percentiles when the `--screenshot` run quits. What
//! `scripts/frame_times.sh` reads into the frame-time table of `docs/results/workbench.md`.

use web_time::Instant;

/// The frames of one run, recorded after the warm-up.
#[derive(Debug)]
pub struct FrameLog {
    path: std::path::PathBuf,
    last_start: Option<Instant>,
    /// `logic()` + `ui()` per frame, ms.
    cpu_ms: Vec<f32>,
    /// From one frame's start to the next's, ms: what a person sees, the render and the
    /// compositor included.
    interval_ms: Vec<f32>,
}

/// Percentiles of a run's frames (nearest rank), ms.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct FrameSummary {
    /// Frames recorded after the warm-up.
    pub frames: usize,
    pub cpu_p50_ms: f32,
    pub cpu_p95_ms: f32,
    pub cpu_max_ms: f32,
    pub interval_p50_ms: f32,
    pub interval_p95_ms: f32,
    pub interval_max_ms: f32,
}

/// The `q`-quantile (0..=1) of `values` by nearest rank; 0 for none.
pub fn percentile(values: &[f32], q: f32) -> f32 {
    let mut v: Vec<f32> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f32::total_cmp);
    let rank = (q.clamp(0.0, 1.0) * v.len() as f32).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

impl FrameLog {
    /// A log to be written to `path`.
    pub fn new(path: std::path::PathBuf) -> Self {
        Self { path, last_start: None, cpu_ms: Vec::new(), interval_ms: Vec::new() }
    }

    /// Where the log goes.
    pub fn path(&self) -> &std::path::Path {
        &self.path
    }

    /// Records a frame that started at `start` and took `cpu_ms`; frames of the warm-up only
    /// set the clock for the next interval.
    pub fn frame(&mut self, start: Instant, cpu_ms: f32, warming_up: bool) {
        if !warming_up {
            self.cpu_ms.push(cpu_ms);
            if let Some(last) = self.last_start {
                self.interval_ms.push(start.duration_since(last).as_secs_f32() * 1e3);
            }
        }
        self.last_start = Some(start);
    }

    /// The percentiles so far.
    pub fn summary(&self) -> FrameSummary {
        let max = |v: &[f32]| v.iter().copied().fold(0.0, f32::max);
        FrameSummary {
            frames: self.cpu_ms.len(),
            cpu_p50_ms: percentile(&self.cpu_ms, 0.5),
            cpu_p95_ms: percentile(&self.cpu_ms, 0.95),
            cpu_max_ms: max(&self.cpu_ms),
            interval_p50_ms: percentile(&self.interval_ms, 0.5),
            interval_p95_ms: percentile(&self.interval_ms, 0.95),
            interval_max_ms: max(&self.interval_ms),
        }
    }

    /// Writes the summary as JSON (a temporary file, then renamed).
    pub fn write(&self) -> Result<(), String> {
        let json = serde_json::to_string_pretty(&self.summary()).map_err(|e| e.to_string())?;
        crisp_expert::write_atomically(&self.path, json.as_bytes()).map_err(|e| format!("{}: {e}", self.path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_nearest_rank() {
        let v: Vec<f32> = (1..=100).map(|i| i as f32).collect();
        assert_eq!(percentile(&v, 0.5), 50.0);
        assert_eq!(percentile(&v, 0.95), 95.0);
        assert_eq!(percentile(&v, 1.0), 100.0);
        assert_eq!(percentile(&[7.0], 0.95), 7.0);
        assert_eq!(percentile(&[], 0.5), 0.0);
        assert_eq!(percentile(&[3.0, f32::NAN, 1.0, 2.0], 0.5), 2.0);
    }

    #[test]
    fn the_warm_up_is_left_out_and_intervals_run_from_start_to_start() {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let mut log = FrameLog::new(dir.path().join("frames.json"));
        let t0 = Instant::now();
        let ms = web_time::Duration::from_millis;
        log.frame(t0, 100.0, true);
        log.frame(t0 + ms(20), 4.0, false);
        log.frame(t0 + ms(36), 6.0, false);
        let s = log.summary();
        assert_eq!(s.frames, 2);
        assert_eq!((s.cpu_p50_ms, s.cpu_max_ms), (4.0, 6.0));
        // Intervals 20 and 16 ms: the warm-up frame started the clock.
        assert!((s.interval_p50_ms - 16.0).abs() < 1e-3 && (s.interval_max_ms - 20.0).abs() < 1e-3, "{s:?}");
        log.write().expect("written");
        let back: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(log.path()).expect("read")).expect("JSON");
        assert_eq!(back["frames"], 2);
    }
}
