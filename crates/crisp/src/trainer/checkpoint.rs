//! Whole-run checkpoints of a [`Trainer`]: every network, optimizer state, replay, expert
//! replay, `D_g`, expert row, normalizer and random stream, so that a resumed run's next epoch
//! is the one the original run would have had. The layout on disk is [`crate::checkpoint`]'s.

use std::path::{Path, PathBuf};

use crisp_learn::checkpoint::{Archive, Array, CheckpointError};

use super::level::Level;
use super::{ExpertRow, TrainError, Trainer};
use crate::checkpoint::{CHECKPOINT_VERSION, CONFIG, epoch_dir, point_latest, read_config};
use crate::config::TrainConfig;
use crate::pip::SubgoalTransition;

fn rows_to_array(rows: impl Iterator<Item = Vec<f32>>, width: usize) -> Array {
    let data: Vec<f32> = rows.flatten().collect();
    Array::F32 { shape: vec![data.len() / width.max(1), width], data }
}

/// `rows` rows of `width` values from buffer `name`; a count the buffer does not hold (a
/// tampered `*.len`) is an error before anything is allocated.
fn array_rows(a: &Archive, name: &str, rows: usize, width: usize) -> Result<Vec<Vec<f32>>, CheckpointError> {
    if width == 0 {
        return Err(a.state_error(format!("{name}: rows of width 0")));
    }
    let values = rows.checked_mul(width).ok_or_else(|| a.state_error(format!("{name}: {rows} rows of {width} values is more than any buffer holds")))?;
    let (_, data) = a.f32s(false, name, Some(values))?;
    Ok(data.chunks_exact(width).map(<[f32]>::to_vec).collect())
}

impl Level {
    pub(super) fn save(&self, prefix: &str, a: &mut Archive) -> Result<(), CheckpointError> {
        self.sac.save(prefix, a)?;
        self.replay.save(&format!("{prefix}.replay"), a);
        self.expert.save(&format!("{prefix}.expert_replay"), a);
        a.put_state(&format!("{prefix}.obs_norm"), &self.obs_norm);
        a.put_state(&format!("{prefix}.goal_norm"), &self.goal_norm);
        a.put_state(&format!("{prefix}.rng"), &self.rng);
        Ok(())
    }

    pub(super) fn load(&mut self, prefix: &str, a: &Archive) -> Result<(), CheckpointError> {
        self.sac.load(prefix, a)?;
        self.replay.load(&format!("{prefix}.replay"), a)?;
        // Checkpoints written before the expert replay existed have none: it is rebuilt with
        // the next `D_g`.
        if a.buffers.contains_key(&format!("{prefix}.expert_replay.lens")) {
            self.expert.load(&format!("{prefix}.expert_replay"), a)?;
        }
        self.obs_norm = a.state(&format!("{prefix}.obs_norm"))?;
        self.goal_norm = a.state(&format!("{prefix}.goal_norm"))?;
        if self.obs_norm.dim() != self.view_dim || self.goal_norm.dim() != self.goal_dim {
            return Err(a.state_error(format!("{prefix}: normalizer dimensions do not match the task")));
        }
        self.rng = a.state(&format!("{prefix}.rng"))?;
        Ok(())
    }
}

impl Trainer {
    /// Writes a checkpoint of the whole run to `dir` (atomically).
    pub fn save_checkpoint(&self, dir: &Path) -> Result<(), TrainError> {
        let mut a = Archive::default();
        a.put_state("version", &CHECKPOINT_VERSION);
        a.put_state("epoch", &self.epoch);
        a.put_state("env_steps", &self.env_steps);
        a.put_state("rng", &self.rng);
        self.low.save("low", &mut a)?;
        if let Some(high) = &self.high {
            high.save("high", &mut a)?;
        }
        if let Some(d) = &self.disc_low {
            d.save("disc_low", &mut a)?;
        }
        if let Some(d) = &self.disc_high {
            d.save("disc_high", &mut a)?;
        }
        let (od, gd, ad) = (self.spec.obs_dim, self.spec.goal_dim, self.spec.action_dim);
        a.put_state("d_g.len", &self.d_g.len());
        a.buffers.insert("d_g.observation".into(), rows_to_array(self.d_g.iter().map(|t| t.observation.clone()), od));
        a.buffers.insert("d_g.next_observation".into(), rows_to_array(self.d_g.iter().map(|t| t.next_observation.clone()), od));
        a.buffers.insert("d_g.subgoal".into(), rows_to_array(self.d_g.iter().map(|t| t.subgoal.clone()), gd));
        a.buffers.insert("d_g.goal".into(), rows_to_array(self.d_g.iter().map(|t| t.goal.clone()), gd));
        let index = |f: &dyn Fn(&SubgoalTransition) -> usize| Array::U64 { shape: vec![self.d_g.len()], data: self.d_g.iter().map(|t| f(t) as u64).collect() };
        a.buffers.insert("d_g.from".into(), index(&|t| t.from));
        a.buffers.insert("d_g.to".into(), index(&|t| t.to));
        a.buffers.insert("d_g.layout".into(), Array::U64 { shape: vec![self.d_g_layouts.len()], data: self.d_g_layouts.clone() });
        for (name, rows, action) in [("low_expert", &self.low_expert, ad), ("high_expert", &self.high_expert, gd)] {
            a.put_state(&format!("{name}.len"), &rows.len());
            a.buffers.insert(format!("{name}.obs"), rows_to_array(rows.iter().map(|r| r.0.clone()), od));
            a.buffers.insert(format!("{name}.goal"), rows_to_array(rows.iter().map(|r| r.1.clone()), gd));
            a.buffers.insert(format!("{name}.action"), rows_to_array(rows.iter().map(|r| r.2.clone()), action));
        }
        a.write_dir(dir)?;
        // The resolved config beside the arrays, as `crisp train` writes it.
        let toml = self.config.to_toml().map_err(|e| TrainError::Config(e.to_string()))?;
        let path = dir.join(CONFIG);
        crisp_expert::write_atomically(&path, toml.as_bytes()).map_err(|source| CheckpointError::Io { path, source })?;
        Ok(())
    }

    /// Rebuilds a run from a checkpoint directory written by [`Trainer::save_checkpoint`]:
    /// the next epoch runs exactly as it would have in the original run.
    pub fn from_checkpoint(dir: &Path) -> Result<Self, TrainError> {
        let config = read_config(dir)?;
        Self::from_checkpoint_with(dir, config)
    }

    /// As [`Trainer::from_checkpoint`], with a config that may change what does not shape the
    /// networks or buffers (epochs, evaluation settings).
    pub fn from_checkpoint_with(dir: &Path, config: TrainConfig) -> Result<Self, TrainError> {
        let a = Archive::read_dir(dir)?;
        let version: u32 = a.state("version")?;
        if version != CHECKPOINT_VERSION {
            return Err(a.state_error(format!("checkpoint version {version}, this build reads {CHECKPOINT_VERSION}")).into());
        }
        let mut t = Trainer::new(config)?;
        t.epoch = a.state("epoch")?;
        t.env_steps = a.state("env_steps")?;
        t.rng = a.state("rng")?;
        t.low.load("low", &a)?;
        if let Some(high) = &mut t.high {
            high.load("high", &a)?;
        }
        if let Some(d) = &mut t.disc_low {
            d.load("disc_low", &a)?;
        }
        if let Some(d) = &mut t.disc_high {
            d.load("disc_high", &a)?;
        }
        let (od, gd, ad) = (t.spec.obs_dim, t.spec.goal_dim, t.spec.action_dim);
        let n: usize = a.state("d_g.len")?;
        let obs = array_rows(&a, "d_g.observation", n, od)?;
        let next = array_rows(&a, "d_g.next_observation", n, od)?;
        let subgoal = array_rows(&a, "d_g.subgoal", n, gd)?;
        let goal = array_rows(&a, "d_g.goal", n, gd)?;
        let (from, to, layouts) = (a.u64s("d_g.from")?, a.u64s("d_g.to")?, a.u64s("d_g.layout")?);
        if from.len() != n || to.len() != n || layouts.len() != n {
            return Err(a.state_error(format!("d_g: index arrays are not {n} long")).into());
        }
        t.d_g = (0..n)
            .map(|i| SubgoalTransition {
                observation: obs[i].clone(),
                subgoal: subgoal[i].clone(),
                goal: goal[i].clone(),
                next_observation: next[i].clone(),
                from: from[i] as usize,
                to: to[i] as usize,
            })
            .collect();
        t.d_g_layouts = layouts.to_vec();
        let expert_rows = |name: &str, action: usize| -> Result<Vec<ExpertRow>, CheckpointError> {
            let n: usize = a.state(&format!("{name}.len"))?;
            let o = array_rows(&a, &format!("{name}.obs"), n, od)?;
            let g = array_rows(&a, &format!("{name}.goal"), n, gd)?;
            let act = array_rows(&a, &format!("{name}.action"), n, action)?;
            Ok(o.into_iter().zip(g).zip(act).map(|((o, g), a)| (o, g, a)).collect())
        };
        t.low_expert = expert_rows("low_expert", ad)?;
        t.high_expert = expert_rows("high_expert", gd)?;
        Ok(t)
    }

    /// Saves a checkpoint into run directory `run` and points `checkpoints/latest` at it.
    /// Returns the checkpoint's directory.
    pub fn save_in_run(&self, run: &Path) -> Result<PathBuf, TrainError> {
        let dir = epoch_dir(run, self.epoch());
        self.save_checkpoint(&dir)?;
        point_latest(run, &dir)?;
        Ok(dir)
    }
}
