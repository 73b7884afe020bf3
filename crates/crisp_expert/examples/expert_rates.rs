//! Success of the scripted experts (table-top, rope, kitchen) over instances 0..N:
//! `cargo run --release -p crisp_expert --example expert_rates -- [N] [task]`;
//! `TRACE=pick:3` prints one episode step by step (`BODIES=1` adds the fingers and contacts).
use crisp_env::{Env, TaskKind};
use crisp_expert::tabletop::TabletopExpertConfig;

fn main() {
    if let Ok(spec) = std::env::var("TRACE") {
        let (task, k) = spec.split_once(':').expect("TRACE=task:instance");
        let task: TaskKind = task.parse().expect("task");
        if task == TaskKind::Rope {
            let mut env = crisp_env::rope::RopeEnv::new();
            let mut obs = env.reset(k.parse().expect("instance"));
            let expert = crisp_expert::rope::RopeExpertConfig::default();
            for t in 0..expert.max_pokes {
                let d = crisp_env::goal_distance(&obs.achieved_goal, &obs.desired_goal);
                let p = crisp_expert::rope::poke(env.config(), &expert, &obs.observation, &obs.desired_goal);
                println!("{t:3} distance {d:.3} poke from {:.3?} at {:.2} rad", p.start, p.angle);
                obs = env.step(&p.to_action(env.config())).expect("step").obs;
            }
            return;
        }
        if task == TaskKind::Kitchen {
            use crisp_env::kitchen::layout;
            let mut env = crisp_env::kitchen::KitchenEnv::new();
            let k: u64 = k.parse().expect("instance");
            let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
            rng.set_stream(k);
            let config = crisp_expert::kitchen::KitchenExpertConfig::default();
            let expert = crisp_expert::kitchen::KitchenExpert::drawn(env.config().clone(), &config, &mut rng);
            let mut obs = env.reset(k);
            for t in 0..env.spec().max_episode_steps {
                let a = expert.act(&obs.observation, &obs.desired_goal);
                let o = &obs.observation;
                let (mw, bb) = (o[layout::MICROWAVE], o[layout::BOTTOM_BURNER]);
                println!("{t:3} g={:.3?} w={:.3} microwave={mw:.3} burner={bb:.3} kettle={:.3?} a={a:.2?}", &o[..3], o[layout::OPENING], &o[layout::KETTLE..layout::KETTLE + 3]);
                let step = env.step(&a).expect("step");
                obs = step.obs;
                if step.success {
                    println!("success after {} steps", t + 1);
                    break;
                }
            }
            return;
        }
        let mut env = crisp_env::tabletop::TabletopEnv::new(task.tabletop().expect("table-top"));
        let k: u64 = k.parse().expect("instance");
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
        rng.set_stream(k);
        let expert = crisp_expert::tabletop::TabletopExpert::drawn(env.config().clone(), &TabletopExpertConfig::default(), &mut rng);
        let mut obs = env.reset(k);
        for t in 0..env.spec().max_episode_steps {
            let a = expert.act(&obs.observation, &obs.desired_goal);
            let s = crisp_env::tabletop::TabletopState::from_observation(&obs.observation);
            println!("{t:3} g={:.3?} o={:.3?} w={:.3} held={} a={:.2?} goal={:.3?}", s.gripper, s.object, s.opening, expert.holds(&s), a, obs.desired_goal);
            obs = env.step(&a).expect("step").obs;
            if std::env::var("BODIES").is_ok() {
                for b in env.scene().bodies.iter().filter(|b| b.name.starts_with("gripper/f")) {
                    println!("      {} {:.4?}", b.name, b.translation);
                }
                println!("      contacts {:?}", env.object_contacts());
            }
        }
        return;
    }
    let n: u64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(100);
    let only = std::env::args().nth(2);
    for task in [TaskKind::Pick, TaskKind::Bin, TaskKind::Hollow, TaskKind::Rope, TaskKind::Kitchen] {
        if only.as_deref().is_some_and(|t| t != task.name()) {
            continue;
        }
        let t0 = std::time::Instant::now();
        let mut ok = 0;
        let mut lens = Vec::new();
        for k in 0..n {
            match crisp_expert::attempt(task, 0, k) {
                Ok(e) => {
                    ok += 1;
                    lens.push(e.actions.len());
                }
                Err(why) => println!("{task} instance {k}: {why}"),
            }
        }
        let mean = lens.iter().sum::<usize>() as f32 / lens.len().max(1) as f32;
        println!("{task}: {ok}/{n} succeed, mean length {mean:.1}, max {:?}, {:.1?}", lens.iter().max(), t0.elapsed());
    }
}
