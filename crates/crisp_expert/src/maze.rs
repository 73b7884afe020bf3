//! The maze expert: an RRT path from the start to the goal, followed by really stepping the
//! task (appendix "Generating expert demonstrations", maze navigation).
//!
//! Two followers ([`MazeExpertConfig::gain`]):
//! - the faithful `maze`'s, as the authors' expert: the path cut into `waypoints` equal pieces,
//!   each end approached by a proportional controller (about 6x the error in metres, clipped)
//!   until within `waypoint_tolerance`, so each waypoint is reached with decaying steps; at the
//!   goal it holds until the horizon `T`, and the demo succeeds when its last step is within
//!   the threshold. A fixed number of waypoints (rather than a fixed spacing) makes the time a
//!   demo takes grow only with the logarithm of its path's length, so short and long paths
//!   alike fill most of the horizon (docs/results/fidelity.md).
//! - `maze-easy`'s: the path covered at constant speed, one point of it per step, ending when
//!   the path is covered.

use crisp_env::Env;
use crisp_env::maze::{GRID, MazeEnv, distance_to_goal};
use rand_chacha::ChaCha8Rng;

use crate::rrt::{self, CollisionChecker, RrtConfig, path_length, point_at};
use crate::{DemoFailure, Episode};

/// Settings of the maze expert.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MazeExpertConfig {
    /// The planner.
    pub rrt: RrtConfig,
    /// Path length covered per step, as a fraction of the action scale (0.96: the action stays
    /// just inside `[-1, 1]` so it is never clipped). `maze-easy` only.
    pub speed: f32,
    /// The action per metre of error toward the current waypoint, clipped to `[-1, 1]`: 6 for
    /// `maze` (the authors' experts' gain, docs/results/fidelity.md); `None` for `maze-easy`
    /// (constant speed along the path).
    pub gain: Option<f32>,
    /// How many equal pieces the path is cut into (10: our choice, measured to give demos
    /// that fill 60-100 % of the horizon, docs/results/fidelity.md).
    pub waypoints: usize,
    /// A waypoint counts as reached within this distance (m; 0.002, measured as `waypoints`).
    pub waypoint_tolerance: f32,
    /// Whether the path's own vertices are waypoints too, between the equal pieces' ends
    /// (false on `maze`; true on `maze-small`, where a chord that cuts a bend meets a wall
    /// corner more often: 8 of its first 100 instances stuck without, measured in
    /// docs/results/fidelity.md). With them every chord is a piece of the planned path.
    pub keep_corners: bool,
}

impl Default for MazeExpertConfig {
    /// `maze-easy`'s expert (constant speed).
    fn default() -> Self {
        Self { rrt: RrtConfig::default(), speed: 0.96, gain: None, waypoints: 10, waypoint_tolerance: 0.002, keep_corners: false }
    }
}

impl MazeExpertConfig {
    /// The faithful maze's expert: waypoints followed with gain 6, on a path planned 0.025 m
    /// clear of the walls (0.01 for `maze-easy`): the chords between waypoints cut the path's
    /// bends, and a gripper that touches a wall stops there. With 0.02, 5 of the first 100
    /// instances got stuck at a wall corner; with 0.025, 1 (docs/results/fidelity.md).
    pub fn proportional() -> Self {
        Self { rrt: RrtConfig { clearance_margin: 0.025, ..RrtConfig::default() }, gain: Some(6.0), ..Self::default() }
    }

    /// The expert of a maze configuration: proportional on `maze` and `maze-small`, constant
    /// speed on `maze-easy`. On `maze-small` ([`Self::small`]) the planner is scaled to its
    /// cells.
    pub fn for_task(maze: &crisp_env::maze::MazeConfig) -> Self {
        match maze.variant {
            crisp_env::maze::MazeVariant::Easy => Self::default(),
            crisp_env::maze::MazeVariant::Faithful => Self::proportional(),
            crisp_env::maze::MazeVariant::Small => Self::small(),
        }
    }

    /// `maze-small`'s expert: [`Self::proportional`] with the planner at the maze's scale, its
    /// edges 0.0225 m (half a cell, as 0.05 m is on `maze`) and its clearance 0.005 m beyond
    /// the 0.01 m gripper (a 0.045 m gate admits at most 0.0125 m), 12 waypoints and the
    /// path's corners among them. Measured over the first 100 training instances
    /// (docs/results/fidelity.md, "maze-small"): 99 succeed, the median demo moves for 67 % of
    /// `T`; with 10 waypoints 100 and 60 %, without the corners 90 and 54 %.
    pub fn small() -> Self {
        let rrt = RrtConfig { step_size: 0.0225, clearance_margin: 0.005, ..RrtConfig::default() };
        Self { rrt, waypoints: 12, keep_corners: true, ..Self::proportional() }
    }
}

/// The collision checker of a maze layout, with the gripper radius plus the margin.
pub fn checker(env: &MazeEnv, margin: f32) -> CollisionChecker {
    let cfg = env.config();
    let lo = cfg.cell_size;
    let hi = cfg.cell_size * (GRID - 1) as f32;
    CollisionChecker::new(&cfg.wall_cuboids(env.layout()), cfg.gripper_radius + margin, cfg.gripper_height, [[lo, lo], [hi, hi]])
}

/// Plans a path on `layout` and turns it into a demo by stepping `env`. The path is followed
/// at constant speed; the recorded states are the ones the physics produced.
pub fn demo(env: &mut MazeEnv, layout: u64, config: &MazeExpertConfig, rng: &mut ChaCha8Rng) -> Result<(Episode, Vec<[f32; 2]>), DemoFailure> {
    let first = env.reset(layout);
    let start = [first.achieved_goal[0], first.achieved_goal[1]];
    let goal = [first.desired_goal[0], first.desired_goal[1]];
    let path = rrt::plan(&checker(env, config.rrt.clearance_margin), start, goal, &config.rrt, rng).map_err(|e| DemoFailure::Planner(e.to_string()))?;
    if let Some(gain) = config.gain {
        return follow_waypoints(env, layout, first, &path, gain, config).map(|e| (e, path));
    }
    let scale = env.config().action_scale;
    let step_len = config.speed * scale;
    let total = path_length(&path);
    let budget = env.spec().max_episode_steps;
    let mut episode = Episode::starting_at(layout, &first);
    let mut covered = 0.0f32;
    let mut obs = first;
    while covered < total {
        if episode.actions.len() >= budget {
            return Err(DemoFailure::TooLong { steps: budget, distance: distance_to_goal(&obs) });
        }
        covered = (covered + step_len).min(total);
        let target = point_at(&path, covered);
        let p = &obs.achieved_goal;
        let action = vec![(target[0] - p[0]) / scale, (target[1] - p[1]) / scale, 0.0, 0.0];
        let step = env.step(&action).map_err(|e| DemoFailure::Env(e.to_string()))?;
        obs = step.obs;
        episode.record(action, &obs);
    }
    let distance = distance_to_goal(&obs);
    if !env.is_success(&obs.achieved_goal, &obs.desired_goal) {
        return Err(DemoFailure::MissedGoal { distance });
    }
    Ok((episode, path))
}

/// The faithful follower: `waypoints` equal pieces of `path`, each end approached with
/// `a = clip(gain * (waypoint - p))` until within `waypoint_tolerance`, then the goal held to
/// the horizon.
fn follow_waypoints(env: &mut MazeEnv, layout: u64, first: crisp_env::Observation, path: &[[f32; 2]], gain: f32, config: &MazeExpertConfig) -> Result<Episode, DemoFailure> {
    let total = path_length(path);
    let pieces = config.waypoints.max(1);
    let mut arcs: Vec<f32> = (1..=pieces).map(|k| total * k as f32 / pieces as f32).collect();
    if config.keep_corners {
        let mut s = 0.0;
        for w in path.windows(2).take(path.len().saturating_sub(2)) {
            s += (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            arcs.push(s);
        }
        arcs.sort_by(f32::total_cmp);
        arcs.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
    }
    let waypoints: Vec<[f32; 2]> = arcs.into_iter().map(|s| point_at(path, s)).collect();
    let mut next = 0usize;
    let horizon = env.spec().max_episode_steps;
    crate::rollout_to_horizon(env, layout, first, horizon, |obs| {
        let p = &obs.achieved_goal;
        let off = |w: [f32; 2]| (w[0] - p[0]).hypot(w[1] - p[1]);
        while next + 1 < waypoints.len() && off(waypoints[next]) < config.waypoint_tolerance {
            next += 1;
        }
        let w = waypoints[next];
        vec![(gain * (w[0] - p[0])).clamp(-1.0, 1.0), (gain * (w[1] - p[1])).clamp(-1.0, 1.0), 0.0, 0.0]
    })
}
