//! PIP on the bundled pick, bin, hollow and kitchen demos with the scripted expert as the
//! primitive.

use crisp::pip::{self, PipConfig, PipVariant};
use crisp_env::TaskKind;

#[test]
fn the_scripted_expert_segments_the_bundled_table_top_demos() {
    for task in [TaskKind::Pick, TaskKind::Bin, TaskKind::Hollow, TaskKind::Kitchen] {
        let (name, bytes) = crisp::bundled_demos(task);
        let demos = crisp_expert::DemoSet::from_npz_bytes(name, bytes, Some(task.make().spec())).expect("bundled demos");
        let episodes = &demos.episodes[..20];
        let (primitive, _) = crisp::primitive::reference(task);
        let make = || task.make();
        let config = PipConfig { variant: PipVariant::Paper, reach_budget: task.make().spec().low_level_horizon.max(15), ..PipConfig::default() };
        let parsed = pip::parse_all(episodes, &make, primitive.as_ref(), &config).expect("parses");
        // The expert made these demos, so from any of their states it reaches later ones: the
        // segments chain from the first state to the last on nearly every demo.
        let chained = parsed
            .iter()
            .zip(episodes)
            .filter(|(p, d)| {
                let s = &p.trace.segments;
                s.first().map(|s| s.start) == Some(0) && s.last().map(|s| s.end) == Some(d.len()) && s.windows(2).all(|w| w[0].end == w[1].start)
            })
            .count();
        assert!(chained >= 18, "{task}: {chained} of 20 demos chain from start to end");
        let stats = pip::stats(episodes, &parsed, &task.make().spec().subgoal_metric);
        assert!(stats.segments_per_demo >= 1.0, "{task}: {stats:?}");
    }
}
