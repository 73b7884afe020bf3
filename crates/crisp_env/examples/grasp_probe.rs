//! Prints a grasp-and-lift trajectory of the pick task, for tuning the gripper physics.
use crisp_env::Env;
use crisp_env::tabletop::{TabletopEnv, TabletopTask, TabletopState};

fn main() {
    let mut env = TabletopEnv::new(TabletopTask::Pick);
    let obs = env.reset(3);
    let s = TabletopState::from_observation(&obs.observation);
    let mut start = s;
    start.gripper = [s.object[0], s.object[1], env.config().gripper.min_height()];
    let obs = env.reset_to_state(&start.to_observation(), &obs.desired_goal).unwrap();
    println!("start {:?}", TabletopState::from_observation(&obs.observation));
    let plan: Vec<[f32; 4]> = std::iter::repeat_n([0.0, 0.0, 0.0, -1.0], 5)
        .chain(std::iter::repeat_n([0.0, 0.0, 1.0, -1.0], 4))
        .chain(std::iter::repeat_n([1.0, 0.5, 0.0, -1.0], 4))
        .chain(std::iter::repeat_n([-1.0, -1.0, 0.3, -1.0], 4))
        .chain(std::iter::repeat_n([0.0, 0.0, 0.0, -1.0], 10))
        .chain(std::iter::repeat_n([0.0, 0.0, 0.0, 1.0], 10))
        .collect();
    for (t, a) in plan.iter().enumerate() {
        let st = env.step(a).unwrap();
        let s = TabletopState::from_observation(&st.obs.observation);
        let q: Vec<f32> = st.obs.observation[6..9].to_vec();
        println!("{t:2} a={a:?} grip={:.3?} obj={:.3?} q={:.3?} open={:.4} rate={:.3} rot={:.3?}", s.gripper, s.object, q, s.opening, s.opening_rate, env.object_rotation());
    }
}
