//! Episodic replay with HER "future" relabeling (Andrychowicz et al. 2017).
//!
//! Episodes are stored whole. A sampled transition `(o_t, a_t, o_{t+1})` keeps its episode's
//! goal with probability `1/(1+k)` and otherwise takes the achieved goal of a uniformly chosen
//! later step `t' in (t, T]` ("future", `k = 4`: 80% relabeled), or in `(t, t + w]` for a
//! buffer with a future window `w` ([`Replay::with_future_window`]: a primitive that only ever
//! pursues a subgoal for `c` steps learns from goals at most `c` steps ahead). The reward is
//! recomputed for the (possibly relabeled) goal by the task's `compute_reward`.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::checkpoint::{Archive, Array, CheckpointError};

/// One stored episode of one level.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReplayEpisode {
    /// `T + 1` observations, flattened `[T+1, obs_dim]`.
    pub obs: Vec<f32>,
    /// `T + 1` achieved goals, flattened `[T+1, goal_dim]`.
    pub achieved: Vec<f32>,
    /// The episode's goal (`goal_dim`; for the low level, each step's subgoal: `[T, goal_dim]`).
    pub goals: Vec<f32>,
    /// `T` actions, flattened `[T, action_dim]`.
    pub actions: Vec<f32>,
    /// `T` extra rewards added to the sparse reward (HIER-NEG's miss penalty; else zero).
    pub penalties: Vec<f32>,
    /// Number of transitions `T`.
    pub len: usize,
    /// Whether the last transition ends the episode: its critic target does not bootstrap
    /// (HAC's subgoal-testing penalty transitions, which HAC discounts by 0). `false` otherwise.
    pub terminal: bool,
}

/// A sampled transition batch, before normalization.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sample {
    /// Rows.
    pub len: usize,
    /// `[len, obs_dim]`.
    pub obs: Vec<f32>,
    /// `[len, goal_dim]`: the goal the transition is judged against.
    pub goals: Vec<f32>,
    /// `[len, action_dim]`.
    pub actions: Vec<f32>,
    /// `[len]`.
    pub rewards: Vec<f32>,
    /// `[len, obs_dim]`.
    pub next_obs: Vec<f32>,
    /// `[len]`: 1 where the transition ends its episode ([`ReplayEpisode::terminal`]), else 0.
    pub dones: Vec<f32>,
}

impl Sample {
    /// Appends `other`'s rows (a batch drawn from two buffers).
    pub fn append(&mut self, other: Sample) {
        self.len += other.len;
        self.obs.extend(other.obs);
        self.goals.extend(other.goals);
        self.actions.extend(other.actions);
        self.rewards.extend(other.rewards);
        self.next_obs.extend(other.next_obs);
        self.dones.extend(other.dones);
    }
}

/// Dimensions of a buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dims {
    /// Observation length.
    pub obs: usize,
    /// Goal length.
    pub goal: usize,
    /// Action length.
    pub action: usize,
}

/// A FIFO buffer of episodes, bounded in transitions.
#[derive(Clone, Debug)]
pub struct Replay {
    dims: Dims,
    capacity: usize,
    episodes: std::collections::VecDeque<ReplayEpisode>,
    transitions: usize,
    /// Whether each step carries its own goal (`goals` is `[T, goal_dim]`).
    per_step_goal: bool,
    /// Relabeled goals come from at most this many steps ahead (`None`: to the episode's end).
    future_window: Option<usize>,
}

impl Replay {
    /// A buffer holding at most `capacity` transitions. `per_step_goal` for buffers whose
    /// goal changes within an episode (the low level's subgoals).
    pub fn new(dims: Dims, capacity: usize, per_step_goal: bool) -> Self {
        Self { dims, capacity, episodes: std::collections::VecDeque::new(), transitions: 0, per_step_goal, future_window: None }
    }

    /// This buffer with relabeled goals drawn from at most `window` steps ahead of the sampled
    /// step (`None`, or 0, keeps HER's whole rest of the episode).
    #[must_use]
    pub fn with_future_window(mut self, window: Option<usize>) -> Self {
        self.future_window = window.filter(|&w| w > 0);
        self
    }

    /// How far ahead relabeled goals may lie (`None`: to the episode's end).
    pub fn future_window(&self) -> Option<usize> {
        self.future_window
    }

    /// The `n` newest episodes, newest first.
    pub fn recent(&self, n: usize) -> impl Iterator<Item = &ReplayEpisode> {
        self.episodes.iter().rev().take(n)
    }

    /// Stored transitions.
    pub fn len(&self) -> usize {
        self.transitions
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.transitions == 0
    }

    /// Drops every episode (the expert replay, rebuilt at each `D_g` rebuild).
    pub fn clear(&mut self) {
        self.episodes.clear();
        self.transitions = 0;
    }

    /// Adds an episode, dropping the oldest ones beyond capacity. Empty episodes are ignored.
    pub fn push(&mut self, episode: ReplayEpisode) {
        if episode.len == 0 {
            return;
        }
        debug_assert_eq!(episode.obs.len(), (episode.len + 1) * self.dims.obs);
        debug_assert_eq!(episode.actions.len(), episode.len * self.dims.action);
        self.transitions += episode.len;
        self.episodes.push_back(episode);
        while self.transitions > self.capacity && self.episodes.len() > 1 {
            if let Some(old) = self.episodes.pop_front() {
                self.transitions -= old.len;
            }
        }
    }

    /// Samples `n` transitions (a uniform episode, then a uniform step), relabeling goals with
    /// probability `future_p` (`1 - 1/(1+k)`), rewards from `reward(achieved_next, goal)`.
    pub fn sample(&self, n: usize, future_p: f64, rng: &mut ChaCha8Rng, reward: &dyn Fn(&[f32], &[f32]) -> f32) -> Sample {
        let Dims { obs: od, goal: gd, action: ad } = self.dims;
        let mut s = Sample { len: n, ..Sample::default() };
        if self.episodes.is_empty() {
            s.len = 0;
            return s;
        }
        for _ in 0..n {
            // As HER's baselines code: a uniform episode, then a uniform step in it.
            let ep = &self.episodes[rng.random_range(0..self.episodes.len())];
            let t = rng.random_range(0..ep.len);
            let goal: &[f32] = if rng.random_bool(future_p) {
                let last = self.future_window.map_or(ep.len, |w| ep.len.min(t + w));
                let future = rng.random_range(t + 1..=last);
                &ep.achieved[future * gd..(future + 1) * gd]
            } else if self.per_step_goal {
                &ep.goals[t * gd..(t + 1) * gd]
            } else {
                &ep.goals[..gd]
            };
            let next_achieved = &ep.achieved[(t + 1) * gd..(t + 2) * gd];
            s.obs.extend_from_slice(&ep.obs[t * od..(t + 1) * od]);
            s.next_obs.extend_from_slice(&ep.obs[(t + 1) * od..(t + 2) * od]);
            s.actions.extend_from_slice(&ep.actions[t * ad..(t + 1) * ad]);
            s.goals.extend_from_slice(goal);
            s.rewards.push(reward(next_achieved, goal) + ep.penalties.get(t).copied().unwrap_or(0.0));
            s.dones.push(if ep.terminal && t + 1 == ep.len { 1.0 } else { 0.0 });
        }
        s
    }
}

impl Replay {
    /// Stores every episode under `prefix` as concatenated arrays plus their lengths.
    pub fn save(&self, prefix: &str, archive: &mut Archive) {
        let mut lens = Vec::with_capacity(self.episodes.len());
        let terminal: Vec<u64> = self.episodes.iter().map(|e| u64::from(e.terminal)).collect();
        let (mut obs, mut achieved, mut goals, mut actions, mut penalties) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for e in &self.episodes {
            lens.push(e.len as u64);
            obs.extend_from_slice(&e.obs);
            achieved.extend_from_slice(&e.achieved);
            goals.extend_from_slice(&e.goals);
            actions.extend_from_slice(&e.actions);
            penalties.extend_from_slice(&e.penalties);
        }
        let flat = |data: Vec<f32>| Array::F32 { shape: vec![data.len()], data };
        archive.buffers.insert(format!("{prefix}.lens"), Array::U64 { shape: vec![lens.len()], data: lens });
        archive.buffers.insert(format!("{prefix}.terminal"), Array::U64 { shape: vec![terminal.len()], data: terminal });
        for (name, data) in [("obs", obs), ("achieved", achieved), ("goals", goals), ("actions", actions), ("penalties", penalties)] {
            archive.buffers.insert(format!("{prefix}.{name}"), flat(data));
        }
    }

    /// Restores the episodes [`Replay::save`] stored into an empty buffer of the same dims.
    pub fn load(&mut self, prefix: &str, archive: &Archive) -> Result<(), CheckpointError> {
        let Dims { obs: od, goal: gd, action: ad } = self.dims;
        let lens = archive.u64s(&format!("{prefix}.lens"))?;
        // Every episode has at least one step, and the stored arrays bound the lengths: with
        // checked sums, a tampered `lens` is an error, not an overflow or a huge allocation.
        if let Some(i) = lens.iter().position(|&l| l == 0) {
            return Err(archive.state_error(format!("{prefix}.lens: episode {i} has length 0")));
        }
        let per_step_goal = self.per_step_goal;
        let too_long = || archive.state_error(format!("{prefix}.lens: the lengths add up to more than the stored arrays hold"));
        let mut total = 0_usize;
        let mut goal_total = 0_usize;
        for &l in lens {
            let l = usize::try_from(l).map_err(|_| too_long())?;
            total = total.checked_add(l).ok_or_else(too_long)?;
            goal_total = goal_total.checked_add(if per_step_goal { l } else { 1 }).ok_or_else(too_long)?;
        }
        let goal_rows = |len: usize| if per_step_goal { len } else { 1 };
        let n = lens.len();
        let times = |rows: usize, width: usize| rows.checked_mul(width).ok_or_else(too_long);
        let get = |name: &str, len: usize| archive.f32s(false, &format!("{prefix}.{name}"), Some(len)).map(|(_, d)| d);
        let states = total.checked_add(n).ok_or_else(too_long)?;
        let obs = get("obs", times(states, od)?)?;
        let achieved = get("achieved", times(states, gd)?)?;
        let goals = get("goals", times(goal_total, gd)?)?;
        let actions = get("actions", times(total, ad)?)?;
        let penalties = get("penalties", total)?;
        // Checkpoints from before terminal episodes existed hold none.
        let terminal_name = format!("{prefix}.terminal");
        let terminal = if archive.buffers.contains_key(&terminal_name) { archive.u64s(&terminal_name)?.to_vec() } else { vec![0; n] };
        if terminal.len() != n {
            return Err(archive.state_error(format!("{prefix}.terminal: {} flags for {n} episodes", terminal.len())));
        }
        self.clear();
        let (mut o, mut g, mut t) = (0, 0, 0);
        for (&len, &end) in lens.iter().zip(&terminal) {
            let len = len as usize;
            let gr = goal_rows(len);
            self.episodes.push_back(ReplayEpisode {
                obs: obs[o * od..(o + len + 1) * od].to_vec(),
                achieved: achieved[o * gd..(o + len + 1) * gd].to_vec(),
                goals: goals[g * gd..(g + gr) * gd].to_vec(),
                actions: actions[t * ad..(t + len) * ad].to_vec(),
                penalties: penalties[t..t + len].to_vec(),
                len,
                terminal: end != 0,
            });
            o += len + 1;
            g += gr;
            t += len;
            self.transitions += len;
        }
        Ok(())
    }
}

/// `future_p` for `k` relabeled goals per real one: `1 - 1/(1+k)` (k = 4 gives 0.8).
pub fn future_p(k: usize) -> f64 {
    1.0 - 1.0 / (1.0 + k as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn line_episode(len: usize) -> ReplayEpisode {
        ReplayEpisode {
            obs: (0..=len).map(|t| t as f32).collect(),
            achieved: (0..=len).map(|t| t as f32).collect(),
            goals: vec![100.0],
            actions: vec![1.0; len],
            penalties: vec![0.0; len],
            len,
            terminal: false,
        }
    }

    #[test]
    fn her_relabels_to_future_achieved_goals_and_recomputes_rewards() {
        let mut r = Replay::new(Dims { obs: 1, goal: 1, action: 1 }, 1000, false);
        r.push(line_episode(10));
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let reward = |a: &[f32], g: &[f32]| if (a[0] - g[0]).abs() < 0.5 { 0.0 } else { -1.0 };
        let s = r.sample(2000, future_p(4), &mut rng, &reward);
        let relabeled = s.goals.iter().filter(|&&g| g != 100.0).count() as f64 / 2000.0;
        assert!((relabeled - 0.8).abs() < 0.03, "{relabeled}");
        for i in 0..s.len {
            let (o, g) = (s.obs[i], s.goals[i]);
            assert!(g == 100.0 || (g > o && g <= 10.0), "a future goal: obs {o}, goal {g}");
            assert_eq!(s.next_obs[i], o + 1.0);
            assert_eq!(s.rewards[i], reward(&[o + 1.0], &[g]));
        }
        assert!(s.rewards.contains(&0.0), "relabeling creates successes");
    }

    #[test]
    fn a_future_window_keeps_relabeled_goals_within_reach() {
        let mut r = Replay::new(Dims { obs: 1, goal: 1, action: 1 }, 1000, false).with_future_window(Some(3));
        r.push(line_episode(50));
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let reward = |a: &[f32], g: &[f32]| if (a[0] - g[0]).abs() < 0.5 { 0.0 } else { -1.0 };
        let s = r.sample(3000, future_p(4), &mut rng, &reward);
        let mut ahead = [0usize; 4];
        for i in 0..s.len {
            let (o, g) = (s.obs[i], s.goals[i]);
            if g != 100.0 {
                let k = (g - o) as usize;
                assert!((1..=3).contains(&k), "goal {g} is {k} steps ahead of {o}");
                ahead[k] += 1;
            }
        }
        assert!(ahead[1..].iter().all(|&n| n > 500), "every offset in the window is drawn: {ahead:?}");
        // Without the window, goals reach far past three steps.
        let mut far = Replay::new(Dims { obs: 1, goal: 1, action: 1 }, 1000, false);
        far.push(line_episode(50));
        let s = far.sample(500, future_p(4), &mut rng, &reward);
        assert!(s.goals.iter().zip(&s.obs).any(|(&g, &o)| g != 100.0 && g - o > 3.0));
    }

    #[test]
    fn capacity_drops_the_oldest_episodes() {
        let mut r = Replay::new(Dims { obs: 1, goal: 1, action: 1 }, 25, false);
        for _ in 0..5 {
            r.push(line_episode(10));
        }
        assert_eq!(r.len(), 20);
    }

    #[test]
    fn a_terminal_episode_ends_in_a_done_and_keeps_its_flag_through_a_checkpoint() {
        let mut r = Replay::new(Dims { obs: 1, goal: 1, action: 1 }, 1000, false);
        r.push(line_episode(3));
        r.push(ReplayEpisode { penalties: vec![-15.0], terminal: true, ..line_episode(1) });
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let reward = |_: &[f32], _: &[f32]| -1.0;
        let s = r.sample(400, 0.0, &mut rng, &reward);
        for i in 0..s.len {
            // Only the penalty transition (reward -1 - 15) is terminal.
            assert_eq!(s.dones[i] == 1.0, s.rewards[i] == -16.0, "row {i}: done {} reward {}", s.dones[i], s.rewards[i]);
        }
        assert!(s.dones.contains(&1.0) && s.dones.contains(&0.0));
        let mut archive = Archive::default();
        r.save("high", &mut archive);
        let mut back = Replay::new(Dims { obs: 1, goal: 1, action: 1 }, 1000, false);
        back.load("high", &archive).expect("loads");
        assert_eq!(back.episodes, r.episodes);
        // A checkpoint written before the flag existed loads with no terminal episode.
        archive.buffers.remove("high.terminal");
        back.load("high", &archive).expect("loads without flags");
        assert!(back.episodes.iter().all(|e| !e.terminal));
    }
}
