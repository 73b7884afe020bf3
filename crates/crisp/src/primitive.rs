//! Low-level primitives that PIP (Algorithm 1) and the workbench's PIP stepper roll out.
//!
//! - [`TrainedPrimitive`]: a frozen copy of a run's low-level policy with its observation and
//!   goal normalizers: what [`crate::trainer::Trainer::primitive`] hands out while training goes
//!   on, what a checkpoint yields, and what a `.safetensors` policy file stores (one file, any
//!   safetensors reader opens it; the normalizers and shapes ride in its metadata).
//! - [`StraightLine`]: the hand-designed maze primitive of the paper's RAPS baseline ("the lower
//!   level primitive travels in a straight line directly towards the subgoal"): a reference
//!   primitive that needs no training, useful to see where walls cut a demo into segments.
//! - [`reference`]: the hand-made primitive of each task: [`StraightLine`] in the maze, the
//!   scripted expert (pursuing the subgoal as its goal) on the table-top tasks, the poke expert
//!   on the rope.

use std::path::Path;

use crisp_env::TaskKind;
use crisp_learn::checkpoint::{Archive, CheckpointError};
use crisp_learn::normalizer::Normalizer;
use crisp_learn::sac::Policy;

use crate::config::TrainConfig;
use crate::error::TrainError;
use crate::pip::Primitive;
use crate::view::{GridView, ObservationView, View};

/// A frozen low-level policy with its normalizers: deterministic actions `tanh(mu)` on
/// `[norm(observation), norm(subgoal)]`.
#[derive(Clone, Debug)]
pub struct TrainedPrimitive {
    /// The task it was trained on.
    pub task: TaskKind,
    /// Where it came from, for display ("crisp-irl seed 0, epoch 150").
    pub label: String,
    /// The training epoch it was taken at.
    pub epoch: usize,
    policy: Policy,
    obs_norm: Normalizer,
    goal_norm: Normalizer,
    /// What the policy sees of an observation (the run's `grid_view` and `observation`).
    view: View,
    /// The length of the task's full observation, before the view.
    obs_dim: usize,
    /// The length of the task's goals.
    goal_dim: usize,
}

/// How a run's primitive is labelled: "crisp-irl seed 0, epoch 150".
pub fn run_label(config: &TrainConfig, epoch: usize) -> String {
    format!("{} seed {}, epoch {epoch}", config.method, config.seed)
}

/// What a policy file stores besides the weights.
#[derive(serde::Serialize, serde::Deserialize)]
struct Meta {
    format: u32,
    task: TaskKind,
    label: String,
    epoch: usize,
    obs_norm: Normalizer,
    goal_norm: Normalizer,
    /// Absent from files written before views: the absolute grid.
    #[serde(default)]
    view: GridView,
    /// Absent from files written before the table-top views: the full observation.
    #[serde(default)]
    observation: ObservationView,
}

const FORMAT: u32 = 1;
const PREFIX: &str = "low";

impl TrainedPrimitive {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(task: TaskKind, spec: &crisp_env::EnvSpec, label: String, epoch: usize, policy: Policy, obs_norm: Normalizer, goal_norm: Normalizer, view: View) -> Self {
        Self { task, label, epoch, policy, obs_norm, goal_norm, view, obs_dim: spec.obs_dim, goal_dim: spec.goal_dim }
    }

    /// The file's bytes: a safetensors file of the actor's weights, with the normalizers,
    /// the network shape and the label in its metadata.
    pub fn to_bytes(&self) -> Result<Vec<u8>, CheckpointError> {
        let mut archive = Archive::default();
        self.policy.save(PREFIX, &mut archive);
        archive.put_state(
            "primitive",
            &Meta {
                format: FORMAT,
                task: self.task,
                label: self.label.clone(),
                epoch: self.epoch,
                obs_norm: self.obs_norm.clone(),
                goal_norm: self.goal_norm.clone(),
                view: self.view.grid,
                observation: self.view.observation,
            },
        );
        archive.to_single_file()
    }

    /// Reads a policy file's bytes; `name` (its path, or a label) appears in errors.
    pub fn from_bytes(name: &str, bytes: &[u8]) -> Result<Self, CheckpointError> {
        let archive = Archive::from_single_file(name, bytes)?;
        let meta: Meta = archive.state("primitive")?;
        if meta.format != FORMAT {
            return Err(archive.state_error(format!("policy file format {} (this build reads {FORMAT})", meta.format)));
        }
        let policy = Policy::load(PREFIX, &archive)?;
        let (o, g) = (meta.obs_norm.dim(), meta.goal_norm.dim());
        if o + g != policy.obs_dim() {
            return Err(archive.state_error(format!("normalizers cover {o} + {g} inputs but the network takes {}", policy.obs_dim())));
        }
        let spec = meta.task.make().spec().clone();
        let view = View { grid: meta.view, observation: meta.observation };
        view.check(&spec).map_err(|e| archive.state_error(e))?;
        let viewed = view.dim(&spec);
        if (o, g, policy.action_dim()) != (viewed, spec.goal_dim, spec.action_dim) {
            return Err(archive.state_error(format!(
                "a primitive of {o}-D observations, {g}-D goals and {}-D actions does not fit task {:?} ({viewed}, {}, {})",
                policy.action_dim(),
                meta.task,
                spec.goal_dim,
                spec.action_dim
            )));
        }
        Ok(Self::new(meta.task, &spec, meta.label, meta.epoch, policy, meta.obs_norm, meta.goal_norm, view))
    }

    /// Writes the policy file atomically (a temporary file, then a rename).
    pub fn save(&self, path: &Path) -> Result<(), CheckpointError> {
        let bytes = self.to_bytes()?;
        crisp_expert::write_atomically(path, &bytes).map_err(|source| CheckpointError::Io { path: path.to_path_buf(), source })
    }

    /// The primitive of a checkpoint directory, or of a run directory's latest checkpoint;
    /// returns the checkpoint it came from too. Reads the checkpoint's config, its state and
    /// its weights, and builds the low-level actor alone: no replay, optimizer or other network
    /// is read or built.
    pub fn from_checkpoint(path: &Path) -> Result<(std::path::PathBuf, Self), TrainError> {
        let dir = crate::checkpoint::resolve(path)?;
        let config = crate::checkpoint::read_config(&dir)?;
        let archive = Archive::read_weights_and_state(&dir)?;
        let spec = config.task.name.make().spec().clone();
        config.view().check(&spec).map_err(|e| archive.state_error(e))?;
        let obs_dim = config.view().dim(&spec);
        let policy = Policy::from_learner(PREFIX, config.low_sac(), obs_dim + spec.goal_dim, spec.action_dim, &archive)?;
        let obs_norm: Normalizer = archive.state(&format!("{PREFIX}.obs_norm"))?;
        let goal_norm: Normalizer = archive.state(&format!("{PREFIX}.goal_norm"))?;
        if (obs_norm.dim(), goal_norm.dim()) != (obs_dim, spec.goal_dim) {
            return Err(archive.state_error(format!("{PREFIX}: normalizer dimensions do not match the task")).into());
        }
        let epoch: usize = archive.state("epoch")?;
        let primitive = Self::new(config.task.name, &spec, run_label(&config, epoch), epoch, policy, obs_norm, goal_norm, config.view());
        Ok((dir, primitive))
    }

    /// Reads a policy file.
    pub fn load(path: &Path) -> Result<Self, CheckpointError> {
        let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io { path: path.to_path_buf(), source })?;
        Self::from_bytes(&path.display().to_string(), &bytes)
    }
}

impl Primitive for TrainedPrimitive {
    fn input_dims(&self) -> Option<(usize, usize)> {
        Some((self.obs_dim, self.goal_dim))
    }

    /// Callers check [`Primitive::input_dims`] first ([`crate::pip::check_fits`]); inputs of
    /// other lengths give an action of NaNs, which every env refuses with an error.
    fn act(&self, observation: &[f32], subgoal: &[f32]) -> Vec<f32> {
        if (observation.len(), subgoal.len()) != (self.obs_dim, self.goal_dim) {
            return vec![f32::NAN; self.policy.action_dim()];
        }
        let mut o = self.view.rows(observation, observation.len()).into_owned();
        let mut g = subgoal.to_vec();
        self.obs_norm.normalize(&mut o);
        self.goal_norm.normalize(&mut g);
        o.extend_from_slice(&g);
        self.policy.act_deterministic(&o, 1)
    }
}

/// RAPS's maze primitive: move straight toward the subgoal. Assumes the observation starts
/// with the gripper position in goal space (true of the maze) and that an action of 1 moves
/// `step` metres (0.05 in the maze). On `maze-easy` it goes at full speed (the action that
/// closes the error in one step, clipped); on the faithful `maze`, whose gripper lags, it is
/// the expert's proportional controller (`gain` times the error, clipped).
#[derive(Clone, Copy, Debug)]
pub struct StraightLine {
    /// Metres per unit action.
    pub step: f32,
    /// Action width (the dimensions past the goal's stay 0).
    pub action_dim: usize,
    /// Action per metre of error; `None`: `1 / step` (deadbeat).
    pub gain: Option<f32>,
}

impl StraightLine {
    /// `maze-easy`'s: 0.05 m per unit action, 4-D actions, deadbeat.
    pub const fn maze() -> Self {
        Self { step: 0.05, action_dim: 4, gain: None }
    }

    /// The maze variant's: deadbeat on `maze-easy`, the maze expert's gain on `maze`.
    pub fn for_task(task: TaskKind) -> Self {
        if task.is_easy() { Self::maze() } else { Self { gain: crisp_expert::maze::MazeExpertConfig::proportional().gain, ..Self::maze() } }
    }
}

/// The scripted table-top expert as a primitive: it moves the object toward the subgoal.
impl Primitive for crisp_expert::tabletop::TabletopExpert {
    fn act(&self, observation: &[f32], subgoal: &[f32]) -> Vec<f32> {
        crisp_expert::tabletop::TabletopExpert::act(self, observation, subgoal).to_vec()
    }
}

/// The kitchen's scripted expert as a primitive: it drives each task element toward the
/// subgoal's value.
impl Primitive for crisp_expert::kitchen::KitchenExpert {
    fn act(&self, observation: &[f32], subgoal: &[f32]) -> Vec<f32> {
        crisp_expert::kitchen::KitchenExpert::act(self, observation, subgoal).to_vec()
    }
}

/// The hand-made primitive of `task`, with a name for display: needs no training and shows
/// how a demo segments under a primitive that reaches what it can.
pub fn reference(task: TaskKind) -> (std::sync::Arc<dyn Primitive + Send + Sync>, &'static str) {
    match (task, task.tabletop_config()) {
        (_, Some(config)) => {
            let expert = crisp_expert::tabletop::TabletopExpertConfig::for_task(&config);
            let expert = crisp_expert::tabletop::TabletopExpert::new(config, expert);
            (std::sync::Arc::new(expert), "scripted expert (pursues the subgoal)")
        }
        (TaskKind::Rope | TaskKind::RopeFree, None) => {
            let rope = task.rope_config().unwrap_or_default();
            let expert = crisp_expert::rope::RopeExpertConfig::default();
            let poke = move |observation: &[f32], subgoal: &[f32]| crisp_expert::rope::poke(&rope, &expert, observation, subgoal).to_action(&rope);
            (std::sync::Arc::new(poke), "poke expert (farthest cylinder toward the subgoal)")
        }
        (TaskKind::Kitchen | TaskKind::KitchenEasy, None) => {
            let kitchen = task.kitchen_config().unwrap_or_default();
            let config = crisp_expert::kitchen::KitchenExpertConfig::for_task(&kitchen);
            let expert = crisp_expert::kitchen::KitchenExpert::new(kitchen, config);
            (std::sync::Arc::new(expert), "scripted expert (drives the microwave and the knob to the subgoal)")
        }
        _ => (std::sync::Arc::new(StraightLine::for_task(task)), "straight line (RAPS maze primitive)"),
    }
}

impl Primitive for StraightLine {
    fn act(&self, observation: &[f32], subgoal: &[f32]) -> Vec<f32> {
        let mut a = vec![0.0; self.action_dim];
        for (i, (g, x)) in subgoal.iter().zip(observation).enumerate().take(self.action_dim) {
            a[i] = match self.gain {
                Some(gain) => (gain * (g - x)).clamp(-1.0, 1.0),
                None => ((g - x) / self.step).clamp(-1.0, 1.0),
            };
        }
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Method, TrainConfig};
    use crate::trainer::Trainer;

    fn tiny() -> Trainer {
        let config = TrainConfig::default().with(|w| {
            w.method = Method::Hier;
            w.budget.epochs = 1;
            w.budget.eval_episodes = 1;
        });
        Trainer::new(config).expect("trainer")
    }

    #[test]
    fn policy_file_round_trip_acts_identically() {
        let trainer = tiny();
        let p = trainer.primitive();
        let bytes = p.to_bytes().expect("bytes");
        let q = TrainedPrimitive::from_bytes("mem", &bytes).expect("read back");
        let obs: Vec<f32> = (0..trainer.env.spec().obs_dim).map(|i| (i as f32 * 0.37).sin()).collect();
        let goal = [0.3, 0.4, 0.42];
        assert_eq!(p.act(&obs, &goal), q.act(&obs, &goal));
        assert_eq!(q.epoch, 0);
        assert_eq!(q.task, TaskKind::Maze);
        // A change of weights changes actions (the round trip is not trivially equal).
        let fresh = Trainer::new(TrainConfig::default().with(|w| {
            w.seed = 9;
            w.method = Method::Hier;
            w.budget.epochs = 1;
        }))
        .expect("trainer")
        .primitive();
        assert_ne!(fresh.act(&obs, &goal), p.act(&obs, &goal));
    }

    #[test]
    fn damaged_policy_files_are_errors_naming_the_file() {
        let bytes = tiny().primitive().to_bytes().expect("bytes");
        let e = TrainedPrimitive::from_bytes("x.safetensors", &bytes[..bytes.len() / 2]).expect_err("truncated");
        assert!(e.to_string().contains("x.safetensors"), "{e}");
        let e = TrainedPrimitive::from_bytes("y.safetensors", b"not a file").expect_err("garbage");
        assert!(e.to_string().contains("y.safetensors"), "{e}");
    }

    /// A policy file of the tiny trainer whose stored state `key` was rewritten by `edit`.
    fn tampered(key: &str, edit: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
        let bytes = tiny().primitive().to_bytes().expect("bytes");
        let mut archive = Archive::from_single_file("mem", &bytes).expect("reads");
        let mut value: serde_json::Value = archive.state(key).expect("stored");
        edit(&mut value);
        archive.put_state(key, &value);
        archive.to_single_file().expect("bytes")
    }

    #[test]
    fn policy_metadata_cannot_build_a_network_its_weights_do_not_hold() {
        for (hidden, says) in
            [(serde_json::json!([0]), "width"), (serde_json::json!([100_000, 100_000, 100_000]), "values, expected"), (serde_json::json!([256, 256]), "more layers")]
        {
            let bytes = tampered("low.policy", |v| v[0]["hidden"] = hidden.clone());
            let e = TrainedPrimitive::from_bytes("p.safetensors", &bytes).expect_err("refused");
            assert!(e.to_string().contains("p.safetensors") && e.to_string().contains(says), "hidden {hidden}: {e}");
        }
        let bytes = tampered("low.policy", |v| v[2] = serde_json::json!(usize::MAX));
        let e = TrainedPrimitive::from_bytes("p.safetensors", &bytes).expect_err("refused");
        assert!(e.to_string().contains("p.safetensors"), "{e}");
        // A weight that is not finite (a diverged run) is refused on load, naming the weight.
        let bytes = tiny().primitive().to_bytes().expect("bytes");
        let mut archive = Archive::from_single_file("mem", &bytes).expect("reads");
        if let Some(crisp_learn::checkpoint::Array::F32 { data, .. }) = archive.weights.get_mut("low.actor.1.weight") {
            data[3] = f32::INFINITY;
        }
        let e = TrainedPrimitive::from_bytes("p.safetensors", &archive.to_single_file().expect("bytes")).expect_err("refused");
        assert!(e.to_string().contains("low.actor.1.weight") && e.to_string().contains("non-finite"), "{e}");
    }

    #[test]
    fn a_primitive_of_another_task_is_refused_before_it_acts() {
        let p = tiny().primitive();
        assert_eq!(p.input_dims(), Some((126, 3)));
        let demos = crisp_expert::DemoSet::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/demos/pick.npz"), None).expect("bundled");
        let mut env = TaskKind::Pick.make();
        let e = crate::pip::parse(env.as_mut(), &p, &demos.episodes[0], 0, &crate::pip::PipConfig::default()).expect_err("refused");
        assert!(e.to_string().contains("observation"), "{e}");
        // Called directly with a wrong length, it gives no panic, only an action every env refuses.
        let a = p.act(&[0.0; 20], &[0.0; 3]);
        assert!(a.iter().all(|v| v.is_nan()) && a.len() == 4, "{a:?}");
        let pick = TaskKind::Pick.make();
        let hand_made = reference(TaskKind::Pick).0;
        assert!(crate::pip::check_fits(hand_made.as_ref(), pick.spec()).is_ok());
    }

    #[test]
    fn a_checkpoints_primitive_is_read_without_the_trainer_and_acts_as_the_runs() {
        let dir = tempfile::tempdir().expect("tempdir");
        for method in [Method::CrispIrl, Method::Bc] {
            let mut trainer = Trainer::new(TrainConfig::smoke().with(|w| {
                w.method = method;
                w.budget.epochs = 2;
            }))
            .expect("trainer");
            trainer.step_epoch().expect("epoch");
            let run = dir.path().join(method.name());
            let checkpoint = trainer.save_in_run(&run).expect("checkpoint");
            let (from, read) = TrainedPrimitive::from_checkpoint(&run).expect("reads the primitive");
            assert_eq!(from, checkpoint);
            let own = trainer.primitive();
            assert_eq!((read.epoch, &read.label, read.task), (1, &own.label, own.task));
            // The same actor: the same actions on states of many instances toward many goals.
            for layout in 0..20 {
                let obs = trainer.env.reset(layout);
                let goal: Vec<f32> = obs.desired_goal.iter().map(|g| g + 0.01 * layout as f32).collect();
                assert_eq!(read.act(&obs.observation, &goal), own.act(&obs.observation, &goal), "{method}: acts as the run's primitive");
            }
            // The same metadata in its policy file (normalizers, label, shape; the weights' ids differ).
            let (a, b) = (read.to_bytes().expect("bytes"), own.to_bytes().expect("bytes"));
            let (a, b) = (Archive::from_single_file("a", &a).expect("reads"), Archive::from_single_file("b", &b).expect("reads"));
            for key in ["primitive", "low.policy"] {
                assert_eq!(a.state::<serde_json::Value>(key).expect("a"), b.state::<serde_json::Value>(key).expect("b"), "{method}: {key}");
            }
        }
    }

    #[test]
    fn straight_line_heads_for_the_subgoal() {
        let p = StraightLine::maze();
        let a = p.act(&[0.1, 0.1, 0.4, 0.0], &[0.2, 0.11, 0.4]);
        assert_eq!(a.len(), 4);
        assert_eq!(a[0], 1.0, "clamped at full speed");
        assert!((a[1] - 0.2).abs() < 1e-4, "{a:?}");
        assert_eq!((a[2], a[3]), (0.0, 0.0));
    }
}
