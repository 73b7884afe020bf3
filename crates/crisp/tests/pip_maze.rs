//! PIP on the bundled maze demos with a scripted straight-line primitive.

use crisp::pip::{self, PipConfig, PipVariant};
use crisp::primitive::StraightLine;
use crisp_env::TaskKind;
use crisp_expert::DemoSet;

/// The bundled demos. The path is read at run time: cargo sets `CARGO_MANIFEST_DIR` for the
/// test process, and a binary reused from a build cache may come from another checkout.
fn bundled() -> std::path::PathBuf {
    std::path::PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").into())).join("../../assets/demos/maze.npz")
}

/// Heads straight for the subgoal at full speed: blind to walls, like an untrained but
/// well-aimed primitive (the gripper's height never changes in the maze, so only x and y move).
const STRAIGHT: StraightLine = StraightLine::maze();

#[test]
fn straight_line_primitive_segments_every_bundled_demo() {
    let demos = DemoSet::load(bundled(), Some(TaskKind::Maze.make().spec())).expect("bundled demos");
    let make = || TaskKind::Maze.make();
    for variant in [PipVariant::Paper, PipVariant::Authors] {
        let config = PipConfig { variant, reach_budget: 15, ..PipConfig::default() };
        let parsed = pip::parse_all(&demos.episodes, &make, &STRAIGHT, &config).expect("parses");
        for (p, d) in parsed.iter().zip(&demos.episodes) {
            // The RRT path is piecewise straight, so a straight-line primitive reaches the
            // goal segment by segment: the segments chain from the start to the final state.
            let segs = &p.trace.segments;
            assert_eq!(segs.first().map(|s| s.start), Some(0), "{variant:?} demo {}", p.trace.demo);
            assert_eq!(segs.last().map(|s| s.end), Some(d.len()), "{variant:?} demo {}", p.trace.demo);
            assert!(segs.windows(2).all(|w| w[0].end == w[1].start));
        }
        let stats = pip::stats(&demos.episodes, &parsed, &crisp_env::GoalMetric::L2);
        assert!(stats.segments_per_demo >= 1.0 && stats.mean_subgoal_distance > 0.0, "{stats:?}");
    }
}

#[test]
fn a_shorter_reach_budget_gives_more_segments() {
    let demos = DemoSet::load(bundled(), Some(TaskKind::Maze.make().spec())).expect("bundled demos");
    let make = || TaskKind::Maze.make();
    let count = |budget| {
        let config = PipConfig { variant: PipVariant::Paper, reach_budget: budget, ..PipConfig::default() };
        pip::stats(&demos.episodes, &pip::parse_all(&demos.episodes, &make, &STRAIGHT, &config).expect("parses"), &crisp_env::GoalMetric::L2).segments_per_demo
    };
    let (short, long) = (count(3), count(15));
    assert!(short > long, "budget 3: {short} segments per demo, budget 15: {long}");
}
