use crisp_env::Env;
use crisp_env::tabletop::{TabletopConfig, TabletopEnv, TabletopTask, TabletopState};
fn run(name: &str, config: TabletopConfig) {
    let mut env = TabletopEnv::with_config(config);
    let obs = env.reset(0);
    let mut s = TabletopState::from_observation(&obs.observation);
    s.gripper = [s.object[0], s.object[1], 0.037];
    let obs = env.reset_to_state(&s.to_observation(), &obs.desired_goal).unwrap();
    let _ = obs;
    for t in 0..3 {
        let st = env.step(&[0.0, 0.0, 0.0, -1.0]).unwrap();
        let s = TabletopState::from_observation(&st.obs.observation);
        println!("{name} {t} open={:.4} obj={:.4?}", s.opening, s.object);
    }
}
fn main() {
    run("hollow", TabletopConfig::new(TabletopTask::Hollow));
    let mut c = TabletopConfig::new(TabletopTask::Hollow);
    c.fixtures.clear();
    run("hollow-nopole", c);
    let mut c = TabletopConfig::new(TabletopTask::Pick);
    c.object = TabletopConfig::new(TabletopTask::Hollow).object;
    run("pick-ring", c);
    let mut c = TabletopConfig::new(TabletopTask::Hollow);
    c.object = TabletopConfig::new(TabletopTask::Pick).object;
    run("hollow-cube", c);
}
