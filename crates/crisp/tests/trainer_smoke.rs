//! Every method runs a few epochs on the maze; the same seed gives the same metrics.

use crisp::config::{Method, TrainConfig};
use crisp::trainer::{EpochMetrics, Trainer};
use crisp_learn::sac::{SacConfig, SacLosses};

fn tiny(method: Method, seed: u64) -> TrainConfig {
    let net = SacConfig { hidden: vec![32, 32], ..SacConfig::default() };
    TrainConfig::default().with(|w| {
        w.method = method;
        w.seed = seed;
        w.budget.epochs = 4;
        w.budget.updates_per_epoch = 2;
        w.budget.batch_size = 32;
        w.budget.expert_batch = 16;
        w.budget.expert_rl_rows = 8;
        w.high = net.clone();
        w.low = net;
        w.regularizer.discriminator = crisp_learn::discriminator::DiscriminatorConfig { hidden: vec![32], ..Default::default() };
        w.pip.period = 2;
        w.budget.eval_every = 2;
        w.budget.eval_episodes = 3;
        w.task.demo_count = Some(6);
    })
}

fn run(config: TrainConfig) -> Vec<EpochMetrics> {
    let mut trainer = Trainer::new(config).expect("valid config");
    let mut out = Vec::new();
    while !trainer.finished() {
        let mut m = trainer.step_epoch().expect("epoch runs").metrics;
        // Timing is not part of the result.
        m.env_steps_per_s = 0.0;
        m.updates_per_s = 0.0;
        out.push(m);
    }
    out
}

#[test]
fn every_method_runs_a_few_epochs() {
    for method in Method::ALL {
        let metrics = run(tiny(method, 0));
        assert_eq!(metrics.len(), 4, "{method}");
        let last = metrics.last().expect("epochs");
        assert!(last.test_success.is_some(), "{method}: evaluated at the end");
        assert!(last.env_steps > 0);
        assert!(last.low.critic.is_finite() && last.low.actor.is_finite(), "{method}: {last:?}");
        let flat = matches!(method, Method::Flat | Method::Dac | Method::Bc);
        assert_eq!(last.high.is_some(), !flat, "{method}");
        assert_eq!(last.subgoal_reach.is_some(), !flat, "{method}");
        assert!(last.subgoal_reach.is_none_or(|r| (0.0..=1.0).contains(&r)));
        assert_eq!(last.disc_low.is_some(), matches!(method, Method::CrispIrl | Method::CrispRpl | Method::Dac), "{method}");
        assert_eq!(last.disc_high.is_some(), matches!(method, Method::CrispIrl | Method::CrispRpl | Method::Saga), "{method}");
        // The flat methods with demos imitate them through the regularizer term.
        if matches!(method, Method::Dac | Method::Bc) {
            assert!(last.low.regularizer > 0.0, "{method}: {last:?}");
        }
        if method == Method::Flat {
            assert_eq!(last.low.regularizer, 0.0, "{method}: {last:?}");
        }
        // RAPS's primitive is scripted: its level never updates.
        assert_eq!(metrics.iter().all(|m| m.low == SacLosses::default()), method == Method::Raps, "{method}");
        let rebuilt = metrics.iter().filter(|m| m.pip.is_some()).count();
        let want = match method {
            Method::CrispIrl | Method::CrispBc => 2, // epochs 0 and 2
            Method::CrispRpl | Method::Rpl => 1,     // fixed windows never change
            _ => 0,
        };
        assert_eq!(rebuilt, want, "{method}");
    }
}

#[test]
fn same_seed_same_metrics() {
    assert_eq!(run(tiny(Method::CrispIrl, 7)), run(tiny(Method::CrispIrl, 7)));
    assert_ne!(run(tiny(Method::Hier, 7)), run(tiny(Method::Hier, 8)));
}

#[test]
fn invalid_configs_are_refused() {
    let err = Trainer::new(TrainConfig::default().with(|w| w.budget.batch_size = 0)).expect_err("invalid");
    assert!(err.to_string().contains("budget.batch_size: must be at least 1"), "{err}");
}

#[test]
fn every_method_runs_on_pick_and_kitchen_and_the_hierarchy_on_bin_hollow_and_rope() {
    use crisp_env::TaskKind;
    let on = |task, method| tiny(method, 0).with(|w| w.budget.epochs = 2).with_task_keeping_budget(task);
    for (task, horizon) in [(TaskKind::Pick, 49), (TaskKind::Kitchen, 280)] {
        for method in Method::ALL {
            if method.spec().primitive == crisp::method::PrimitiveKind::HandMade {
                let err = Trainer::new(on(task, method)).expect_err("no hand-designed primitive");
                assert!(err.to_string().contains("needs a hand-designed primitive"), "{task}: {err}");
                continue;
            }
            let metrics = run(on(task, method));
            let last = metrics.last().expect("epochs");
            assert!(last.test_success.is_some() && last.low.critic.is_finite(), "{task} {method}: {last:?}");
            if task == TaskKind::Kitchen && method.spec().hierarchical() {
                // A kitchen subgoal snapped to an element's closed value can hold at the start:
                // the low level, stopping on reach, spends no step on it, so a hierarchy's
                // episode may end before T after its H subgoals.
                assert!(last.env_steps > 0 && last.env_steps <= 2 * horizon, "{task} {method}: {}", last.env_steps);
            } else {
                assert_eq!(last.env_steps, 2 * horizon, "{task} {method}: two episodes of T = {horizon}");
            }
        }
    }
    for task in [TaskKind::Bin, TaskKind::Hollow, TaskKind::Rope] {
        let metrics = run(on(task, Method::CrispIrl));
        let last = metrics.last().expect("epochs");
        assert!(last.low.critic.is_finite() && last.disc_low.is_some(), "{task}: {last:?}");
        assert!(metrics[0].pip.is_some(), "{task}: D_g built from the bundled demos");
    }
}

/// `with_task` sets the task's psi and its full epoch budget; the smoke runs keep theirs.
trait KeepBudget {
    fn with_task_keeping_budget(self, task: crisp_env::TaskKind) -> Self;
}

impl KeepBudget for TrainConfig {
    fn with_task_keeping_budget(self, task: crisp_env::TaskKind) -> Self {
        let (epochs, pip_period) = (self.budget.epochs, self.pip.period);
        self.with_task(task).with(|w| {
            w.budget.epochs = epochs;
            w.pip.period = pip_period;
        })
    }
}

#[test]
fn the_low_level_can_have_its_own_regularizer_weight() {
    let base = tiny(Method::CrispIrl, 5);
    // The same weight given explicitly changes nothing.
    assert_eq!(run(base.clone().with(|w| w.regularizer.low_psi = Some(base.regularizer.psi))), run(base.clone()));
    // Weight 0 on the low level changes its actor loss; the high level's first update, on data
    // collected before any update, is untouched.
    let first = |c: TrainConfig| Trainer::new(c).expect("valid").step_epoch().expect("epoch").metrics;
    let (shared, own) = (first(base.clone()), first(base.with(|w| w.regularizer.low_psi = Some(0.0))));
    assert_eq!(shared.high, own.high);
    assert_ne!(shared.low.actor, own.low.actor);
}

#[test]
fn bc_regresses_onto_the_demos_and_dac_trains_its_discriminator_on_them() {
    let config = |method| {
        tiny(method, 3).with(|w| {
            w.budget.epochs = 30;
            w.budget.updates_per_epoch = 5;
            w.budget.eval_every = 30;
            w.budget.eval_episodes = 1;
        })
    };
    let bc = run(config(Method::Bc));
    let first: f32 = bc[..3].iter().map(|m| m.low.regularizer).sum::<f32>() / 3.0;
    let last: f32 = bc[bc.len() - 3..].iter().map(|m| m.low.regularizer).sum::<f32>() / 3.0;
    assert!(last < 0.5 * first, "the BC loss falls as the policy fits the demos: {first} -> {last}");
    let dac = run(config(Method::Dac));
    let d = dac.last().and_then(|m| m.disc_low.clone()).expect("DAC has a discriminator");
    // LSGAN targets 1 for the expert and 0 for the policy: trained, it tells them apart.
    assert!(d.expert_mean > d.policy_mean, "{d:?}");
}

#[test]
fn rates_outside_zero_one_are_refused_by_name() {
    for (config, name) in [
        (TrainConfig::default().with(|w| w.baselines.subgoal_test_prob = 1.5), "baselines.subgoal_test_prob"),
        (TrainConfig::default().with(|w| w.protocol.random_eps = -0.1), "protocol.random_eps"),
    ] {
        let err = Trainer::new(config).expect_err("invalid");
        assert!(err.to_string().contains(&format!("{name}: must be in [0, 1]")), "{err}");
    }
}
