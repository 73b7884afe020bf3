//! Rapidly-exploring random trees (RRT) in the maze's plane, with parry collision checks.
//!
//! The appendix ("Generating expert demonstrations", maze) plans expert paths with RRT. Here
//! the gripper is a parry ball of its collision radius plus a safety margin, the walls are
//! parry cuboids, and an edge is free when the ball swept along it (a shape cast) hits no wall.
//! A found path is shortened by greedy shortcutting: from each vertex, jump to the farthest
//! later vertex in direct sight.

use rand::Rng;
use rapier3d::math::{Pose, Vector};
use rapier3d::parry::query::{ShapeCastOptions, cast_shapes, intersection_test};
use rapier3d::parry::shape::{Ball, Cuboid};

/// RRT settings. Defaults suit the 1.1 m maze.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RrtConfig {
    /// Maximum tree extensions before giving up (20000).
    pub max_iterations: usize,
    /// Longest edge added in one extension, metres (0.05).
    pub step_size: f32,
    /// Probability of sampling the goal instead of a uniform point (0.1).
    pub goal_bias: f64,
    /// Clearance kept from walls beyond the gripper radius, metres (0.01).
    pub clearance_margin: f32,
}

impl Default for RrtConfig {
    fn default() -> Self {
        Self { max_iterations: 20_000, step_size: 0.05, goal_bias: 0.1, clearance_margin: 0.01 }
    }
}

/// Why planning failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RrtError {
    /// The start itself collides.
    #[error("the start ({0:.3}, {1:.3}) is in collision")]
    StartInCollision(f32, f32),
    /// The goal itself collides.
    #[error("the goal ({0:.3}, {1:.3}) is in collision")]
    GoalInCollision(f32, f32),
    /// No path within the iteration budget.
    #[error("no path found in {0} iterations")]
    NoPath(usize),
}

/// Collision queries of a ball against static axis-aligned boxes, in the xy plane at a fixed
/// height.
#[derive(Clone, Debug)]
pub struct CollisionChecker {
    walls: Vec<(Pose, Cuboid)>,
    ball: Ball,
    height: f32,
    bounds: [[f32; 2]; 2],
}

impl CollisionChecker {
    /// A checker for a ball of `radius` at `height` among `walls` (`(centre, half_extents)`),
    /// sampling within `bounds` (`[min, max]` in xy).
    pub fn new(walls: &[([f32; 3], [f32; 3])], radius: f32, height: f32, bounds: [[f32; 2]; 2]) -> Self {
        let walls = walls.iter().map(|(c, h)| (Pose::from_translation(Vector::from_array(*c)), Cuboid::new(Vector::from_array(*h)))).collect();
        Self { walls, ball: Ball::new(radius), height, bounds }
    }

    fn pose(&self, p: [f32; 2]) -> Pose {
        Pose::translation(p[0], p[1], self.height)
    }

    /// Whether the ball at `p` touches no wall.
    pub fn point_free(&self, p: [f32; 2]) -> bool {
        let at = self.pose(p);
        self.walls.iter().all(|(pose, cuboid)| !intersection_test(&at, &self.ball, pose, cuboid).is_ok_and(|hit| hit.intersecting))
    }

    /// Whether the ball swept from `a` to `b` touches no wall.
    pub fn segment_free(&self, a: [f32; 2], b: [f32; 2]) -> bool {
        if !self.point_free(a) {
            return false;
        }
        let at = self.pose(a);
        let vel = Vector::new(b[0] - a[0], b[1] - a[1], 0.0);
        let options = ShapeCastOptions::with_max_time_of_impact(1.0);
        self.walls.iter().all(|(pose, cuboid)| matches!(cast_shapes(&at, vel, &self.ball, pose, Vector::ZERO, cuboid, options), Ok(None)))
    }

    fn sample(&self, rng: &mut impl Rng) -> [f32; 2] {
        let [lo, hi] = self.bounds;
        [rng.random_range(lo[0]..hi[0]), rng.random_range(lo[1]..hi[1])]
    }
}

fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Plans a collision-free path from `start` to `goal` (both included), then shortens it.
pub fn plan(checker: &CollisionChecker, start: [f32; 2], goal: [f32; 2], config: &RrtConfig, rng: &mut impl Rng) -> Result<Vec<[f32; 2]>, RrtError> {
    if !checker.point_free(start) {
        return Err(RrtError::StartInCollision(start[0], start[1]));
    }
    if !checker.point_free(goal) {
        return Err(RrtError::GoalInCollision(goal[0], goal[1]));
    }
    let mut nodes = vec![start];
    let mut parents = vec![usize::MAX];
    let mut reached = checker.segment_free(start, goal).then_some(0);
    for _ in 0..config.max_iterations {
        if reached.is_some() {
            break;
        }
        let target = if rng.random_bool(config.goal_bias) { goal } else { checker.sample(rng) };
        let (near, d) = nodes.iter().enumerate().map(|(i, &n)| (i, dist(n, target))).min_by(|a, b| a.1.total_cmp(&b.1)).unwrap_or((0, 0.0));
        if d <= f32::EPSILON {
            continue;
        }
        let from = nodes[near];
        let t = (config.step_size / d).min(1.0);
        let new = [from[0] + t * (target[0] - from[0]), from[1] + t * (target[1] - from[1])];
        if !checker.segment_free(from, new) {
            continue;
        }
        nodes.push(new);
        parents.push(near);
        let id = nodes.len() - 1;
        if dist(new, goal) <= config.step_size && checker.segment_free(new, goal) {
            reached = Some(id);
        }
    }
    let Some(mut at) = reached else {
        return Err(RrtError::NoPath(config.max_iterations));
    };
    let mut path = vec![goal];
    loop {
        path.push(nodes[at]);
        if parents[at] == usize::MAX {
            break;
        }
        at = parents[at];
    }
    path.reverse();
    Ok(shortcut(checker, &path))
}

/// Greedy shortcutting: keep the first vertex, then repeatedly jump to the farthest later
/// vertex reachable in a straight collision-free line.
pub fn shortcut(checker: &CollisionChecker, path: &[[f32; 2]]) -> Vec<[f32; 2]> {
    let Some(&first) = path.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut i = 0;
    while i + 1 < path.len() {
        let j = (i + 1..path.len()).rev().find(|&j| checker.segment_free(path[i], path[j])).unwrap_or(i + 1);
        out.push(path[j]);
        i = j;
    }
    out
}

/// Total length of a polyline.
pub fn path_length(path: &[[f32; 2]]) -> f32 {
    path.windows(2).map(|w| dist(w[0], w[1])).sum()
}

/// The point at arc length `s` along a polyline (clamped to its ends).
pub fn point_at(path: &[[f32; 2]], mut s: f32) -> [f32; 2] {
    for w in path.windows(2) {
        let l = dist(w[0], w[1]);
        if s <= l && l > 0.0 {
            let t = s / l;
            return [w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1])];
        }
        s -= l;
    }
    path.last().copied().unwrap_or([0.0, 0.0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn corridor() -> CollisionChecker {
        // A 1x1 box with one wall across the middle leaving a gap at the top.
        let walls = [([0.5, 0.4, 0.05], [0.05, 0.4, 0.05])];
        CollisionChecker::new(&walls, 0.02, 0.05, [[0.0, 0.0], [1.0, 1.0]])
    }

    #[test]
    fn checker_sees_walls() {
        let c = corridor();
        assert!(c.point_free([0.2, 0.2]));
        assert!(!c.point_free([0.5, 0.2]));
        assert!(!c.point_free([0.44, 0.2]), "within the ball radius of the wall face");
        assert!(!c.segment_free([0.2, 0.2], [0.8, 0.2]));
        assert!(c.segment_free([0.2, 0.9], [0.8, 0.9]));
    }

    #[test]
    fn rrt_goes_around_the_wall() {
        let c = corridor();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let path = plan(&c, [0.2, 0.2], [0.8, 0.2], &RrtConfig::default(), &mut rng).expect("a path exists");
        assert_eq!(path.first(), Some(&[0.2, 0.2]));
        assert_eq!(path.last(), Some(&[0.8, 0.2]));
        for w in path.windows(2) {
            assert!(c.segment_free(w[0], w[1]));
        }
        assert!(path.iter().any(|p| p[1] > 0.8), "passes through the gap: {path:?}");
        // Shortcutting leaves few vertices: the two corners of the gap, roughly.
        assert!(path.len() <= 6, "{path:?}");
    }

    #[test]
    fn blocked_goal_is_reported() {
        let c = corridor();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let err = plan(&c, [0.2, 0.2], [0.5, 0.2], &RrtConfig::default(), &mut rng).unwrap_err();
        assert!(matches!(err, RrtError::GoalInCollision(..)));
    }

    #[test]
    fn point_at_walks_the_polyline() {
        let p = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
        assert_eq!(point_at(&p, 0.5), [0.5, 0.0]);
        assert_eq!(point_at(&p, 1.5), [1.0, 0.5]);
        assert_eq!(point_at(&p, 9.0), [1.0, 1.0]);
        assert!((path_length(&p) - 2.0).abs() < 1e-6);
    }
}
