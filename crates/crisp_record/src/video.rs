//! A PIP parse as an animated GIF: the stepper's playback, one frame per primitive attempt,
//! drawn off screen ([`crate::raster`]) and encoded with the `gif` crate.

use crisp::pip::Parsed;
use crisp_env::{Projection, TaskKind, goal_point};
use crisp_expert::Episode;

use crate::raster::{Overlay, RasterError, Rgb, render};

use crisp_env::projection::palette::{DG, MISSED, PATH, REACHED, RUNNING as CANDIDATE};

/// Why a video could not be made.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    /// A frame could not be drawn.
    #[error(transparent)]
    Raster(#[from] RasterError),
    /// The encoder refused the frames.
    #[error("GIF encoding: {0}")]
    Gif(String),
    /// Nothing to show.
    #[error("no frames: {0}")]
    Empty(&'static str),
}

/// One frame per attempt of `parsed` on `demo` (the task's own view, its instance's scene),
/// then one of the result: the demo's path; earlier attempts faint (green reached, red
/// missed); the current one bold with its candidate ringed; the subgoals found so far.
pub fn pip_frames(task: TaskKind, demo: &Episode, parsed: &Parsed, width: u32, height: u32) -> Result<Vec<Rgb>, VideoError> {
    let mut env = task.make();
    env.reset(demo.layout);
    let scene = env.scene();
    let projection = Projection::for_task(task);
    let at = |v: &[f32]| goal_point(task, v);
    let demo_path = Overlay::Path { points: demo.achieved_goals.iter().map(|g| at(g)).collect(), rgb: PATH, alpha: 255, width: 2.0 };
    let attempts = &parsed.trace.attempts;
    let mut frames = Vec::with_capacity(attempts.len() + 1);
    for k in 0..=attempts.len() {
        let mut overlays = vec![demo_path.clone()];
        for (j, a) in attempts.iter().enumerate().take(k + 1) {
            let current = j == k;
            let rgb = if a.reached { REACHED } else { MISSED };
            overlays.push(Overlay::Path { points: a.path.iter().map(|g| at(g)).collect(), rgb, alpha: if current { 255 } else { 110 }, width: if current { 3.0 } else { 1.5 } });
            if current && let Some(goal) = demo.achieved_goals.get(a.candidate) {
                overlays.push(Overlay::Ring { at: at(goal), rgb: CANDIDATE, radius: 0.03 });
            }
        }
        // Subgoals: the segment ends decided by the attempts shown so far (all at the end).
        let shown = attempts.get(..k.min(attempts.len())).unwrap_or_default();
        for s in &parsed.trace.segments {
            let decided = k == attempts.len() || shown.iter().any(|a| a.from == s.start && a.candidate > s.end);
            if let Some(goal) = demo.achieved_goals.get(s.end).filter(|_| decided) {
                overlays.push(Overlay::Dot { at: at(goal), rgb: DG, radius: 0.015 });
            }
        }
        frames.push(render(&scene, projection, width, height, &overlays)?);
    }
    Ok(frames)
}

/// `frames` as an endlessly looping GIF, `delay_cs` hundredths of a second per frame (the last
/// one held four times as long).
pub fn gif(frames: &[Rgb], delay_cs: u16) -> Result<Vec<u8>, VideoError> {
    let first = frames.first().ok_or(VideoError::Empty("a GIF needs a frame"))?;
    let (w, h) = (u16::try_from(first.width).map_err(|e| VideoError::Gif(e.to_string()))?, u16::try_from(first.height).map_err(|e| VideoError::Gif(e.to_string()))?);
    let mut out = Vec::new();
    {
        let mut encoder = gif::Encoder::new(&mut out, w, h, &[]).map_err(|e| VideoError::Gif(e.to_string()))?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(|e| VideoError::Gif(e.to_string()))?;
        for (i, f) in frames.iter().enumerate() {
            if (f.width, f.height) != (first.width, first.height) {
                return Err(VideoError::Gif(format!("frame {i} is {}x{}, the first {}x{}", f.width, f.height, first.width, first.height)));
            }
            let mut frame = gif::Frame::from_rgb_speed(w, h, &f.pixels, 10);
            frame.delay = if i + 1 == frames.len() { delay_cs.saturating_mul(4) } else { delay_cs };
            encoder.write_frame(&frame).map_err(|e| VideoError::Gif(e.to_string()))?;
        }
    }
    Ok(out)
}

/// [`pip_frames`] as a GIF at 4 frames per second: what the workbench's *PIP playback as GIF*
/// and `crisp parse --gif` write.
pub fn pip_gif(task: TaskKind, demo: &Episode, parsed: &Parsed, width: u32, height: u32) -> Result<Vec<u8>, VideoError> {
    gif(&pip_frames(task, demo, parsed, width, height)?, 25)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_parse_becomes_one_frame_per_attempt_and_a_gif_that_decodes_to_them() {
        let task = TaskKind::Maze;
        let (name, bytes) = crisp::bundled_demos(task);
        let demos = crisp_expert::DemoSet::from_npz_bytes(name, bytes, None).expect("demos");
        let crisp::oracle::HandMade { primitive, pip, .. } = crisp::oracle::HandMade::for_task(task);
        let mut env = task.make();
        let parsed = crisp::pip::parse(env.as_mut(), primitive.as_ref(), &demos.episodes[0], 0, &pip).expect("parse");
        let frames = pip_frames(task, &demos.episodes[0], &parsed, 120, 100).expect("frames");
        assert_eq!(frames.len(), parsed.trace.attempts.len() + 1);
        // Attempts add pixels: the last frame differs from the first.
        assert_ne!(frames[0], frames[frames.len() - 1]);
        let bytes = gif(&frames, 25).expect("gif");
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::RGBA);
        let mut decoder = options.read_info(bytes.as_slice()).expect("a GIF");
        assert_eq!((decoder.width(), decoder.height()), (120, 100));
        let mut count = 0;
        while let Some(frame) = decoder.read_next_frame().expect("a frame") {
            count += 1;
            assert_eq!(frame.delay, if count == frames.len() { 100 } else { 25 });
        }
        assert_eq!(count, frames.len());
        assert!(matches!(gif(&[], 25), Err(VideoError::Empty(_))));
    }
}
