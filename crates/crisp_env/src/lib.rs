//! Goal-conditioned robotic tasks on [rapier3d], behind one [`Env`] trait.
//!
//! Part of CRISP Workbench. Every task here is goal-conditioned in the style of gymnasium's
//! `GoalEnv`: an [`Observation`] holds the observation vector, the achieved goal and the
//! desired goal; [`Env::compute_reward`] works on any (achieved, desired) pair so learners can
//! relabel goals (HER); and every task can be reset to **any state** from an observation
//! vector ([`Env::reset_to_state`]), which primitive-informed parsing (PIP, Algorithm 1 of the
//! paper) depends on.
//!
//! Invariants:
//! - An env does no IO and reads no clock: the same seed and the same actions give the same
//!   trajectory, bit for bit (rapier is deterministic on one platform).
//! - Bad input (wrong dimensions, NaN, an infeasible state) is an [`EnvError`], never a panic.
//! - [`Env::scene`] describes every body with its shape and pose, so viewers and recorders
//!   draw the task without knowing it.
//!
//! Tasks: [`maze::MazeEnv`] (four-room maze navigation), [`tabletop::TabletopEnv`] (pick and
//! place, bin, hollow: a two-finger gripper that grasps by contact and friction),
//! [`rope::RopeEnv`] (15 linked cylinders moved by pokes) and [`kitchen::KitchenEnv`] (open the
//! microwave, turn the bottom burner knob).

mod env;
pub mod kitchen;
pub mod maze;
pub mod motion;
pub mod perspective;
pub mod projection;
pub mod rope;
mod scene;
pub mod tabletop;
mod task;

pub use env::{Env, EnvError, EnvSpec, GoalMetric, MetricElement, Observation, Split, Step, goal_distance};
pub use projection::{Footprint, Projection, flat_bodies};
pub use scene::{BodyKind, Scene, SceneBody, SceneMarker, SceneShape, goal_chain, goal_point};
pub use task::{TaskKind, UnknownTask};
