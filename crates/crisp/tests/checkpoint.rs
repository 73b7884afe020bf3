//! A checkpoint resumes a run exactly: the epochs after it give identical metrics.

use crisp::checkpoint;
use crisp::config::{Method, TrainConfig};
use crisp::trainer::{EpochMetrics, Trainer};
use crisp_learn::sac::SacConfig;

fn tiny(method: Method) -> TrainConfig {
    let net = SacConfig { hidden: vec![24, 24], ..SacConfig::default() };
    TrainConfig::default().with(|w| {
        w.method = method;
        w.seed = 3;
        w.budget.epochs = 6;
        w.budget.updates_per_epoch = 2;
        w.budget.batch_size = 32;
        w.budget.expert_batch = 16;
        w.budget.expert_rl_rows = 8;
        w.high = net.clone();
        w.low = net;
        w.regularizer.discriminator = crisp_learn::discriminator::DiscriminatorConfig { hidden: vec![24], ..Default::default() };
        w.pip.period = 4;
        w.budget.eval_every = 2;
        w.budget.eval_episodes = 2;
        w.task.demo_count = Some(5);
    })
}

fn epoch(t: &mut Trainer) -> EpochMetrics {
    let mut m = t.step_epoch().expect("epoch runs").metrics;
    m.env_steps_per_s = 0.0;
    m.updates_per_s = 0.0;
    m
}

#[test]
fn a_checkpoint_round_trip_resumes_to_identical_next_epoch_losses() {
    // IRL has every part (two levels, two discriminators, D_g, a PIP rebuild at epoch 4); BC
    // the Q-filter path; flat the single-level layout.
    for method in [Method::CrispIrl, Method::CrispBc, Method::Flat] {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut original = Trainer::new(tiny(method)).expect("valid");
        for _ in 0..3 {
            epoch(&mut original);
        }
        let saved = original.save_in_run(dir.path()).expect("checkpoint");
        let after: Vec<_> = (0..3).map(|_| epoch(&mut original)).collect();

        let mut resumed = Trainer::from_checkpoint(&checkpoint::resolve(dir.path()).expect("latest")).expect("resume");
        assert_eq!(resumed.epoch(), 3);
        let again: Vec<_> = (0..3).map(|_| epoch(&mut resumed)).collect();
        assert_eq!(after, again, "{method}: resumed run differs (checkpoint {})", saved.display());
        assert!(after[0].low.critic > 0.0 && after[0].low.critic.is_finite());
    }
}

#[test]
fn a_damaged_checkpoint_is_a_clear_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut t = Trainer::new(tiny(Method::Hier)).expect("valid");
    epoch(&mut t);
    let ckpt = t.save_in_run(dir.path()).expect("checkpoint");
    let buffers = ckpt.join("buffers.safetensors");
    let bytes = std::fs::read(&buffers).expect("read");
    std::fs::write(&buffers, &bytes[..bytes.len() / 2]).expect("truncate");
    let err = Trainer::from_checkpoint(&ckpt).expect_err("truncated").to_string();
    assert!(err.contains("buffers.safetensors"), "{err}");
    let err = checkpoint::resolve(&dir.path().join("nothing-here")).expect_err("no checkpoint").to_string();
    assert!(err.contains("nothing-here"), "{err}");
}

/// A checkpoint whose state or buffers were edited is refused with the entry's name: no panic,
/// no overflow, no allocation the files cannot back.
#[test]
fn a_tampered_checkpoint_is_a_clear_error_not_a_panic() {
    use crisp_learn::checkpoint::{Archive, Array};
    let dir = tempfile::tempdir().expect("tempdir");
    let mut t = Trainer::new(tiny(Method::CrispIrl)).expect("valid");
    epoch(&mut t);
    let ckpt = t.save_in_run(&dir.path().join("run")).expect("checkpoint");
    let tamper = |name: &str, edit: &dyn Fn(&mut Archive)| -> String {
        let mut a = Archive::read_dir(&ckpt).expect("reads");
        edit(&mut a);
        let out = dir.path().join(name);
        a.write_dir(&out).expect("writes");
        std::fs::copy(ckpt.join("config.toml"), out.join("config.toml")).expect("config");
        Trainer::from_checkpoint(&out).expect_err("tampered").to_string()
    };
    let err = tamper("dg-len", &|a| a.put_state("d_g.len", &(usize::MAX / 2)));
    assert!(err.contains("d_g.observation"), "{err}");
    let err = tamper("std-short", &|a| {
        let mut n: serde_json::Value = a.state("low.obs_norm").expect("stored");
        n["std"].as_array_mut().expect("std").truncate(3);
        a.put_state("low.obs_norm", &n);
    });
    assert!(err.contains("low.obs_norm") && err.contains("std has 3 values"), "{err}");
    let err = tamper("raw-clip", &|a| {
        let mut n: serde_json::Value = a.state("high.goal_norm").expect("stored");
        n["config"]["raw_clip"] = serde_json::json!(-1.0);
        a.put_state("high.goal_norm", &n);
    });
    assert!(err.contains("high.goal_norm") && err.contains("raw_clip"), "{err}");
    for (what, lens) in [("overflow", vec![u64::MAX, 2]), ("zero", vec![0]), ("too long", vec![1 << 40])] {
        let err = tamper(what, &|a| {
            a.buffers.insert("low.replay.lens".into(), Array::U64 { shape: vec![lens.len()], data: lens.clone() });
        });
        assert!(err.contains("low.replay"), "{what}: {err}");
    }
}
