use super::*;

#[test]
fn a_partial_config_changes_only_what_it_names_and_keeps_its_base() {
    let pick = TrainConfig::default().with_task(TaskKind::Pick);
    let text = "version = 2\n[regularizer]\npsi = 0.01\n[high]\nhidden = [64, 64]\n[pip]\nvariant = \"authors\"\n[task]\ndemos = \"x.npz\"\n";
    let c = TrainConfig::from_toml(text, &pick).expect("parses");
    assert_eq!(c.regularizer.psi, 0.01);
    assert_eq!(c.high.hidden, vec![64, 64]);
    assert_eq!(c.high.action_l2, 0.0, "the rest of [high] is the preset's, not SacConfig::default()'s");
    assert_eq!(c.pip.variant, PipRule::Authors);
    assert_eq!(c.pip.reach_budget, pick.pip.reach_budget);
    assert_eq!(c.task.demos.as_deref(), Some(Path::new("x.npz")));
    assert_eq!(c.task.name, TaskKind::Pick, "a [task] that sets an unset field keeps the rest of the base's");
    assert_eq!(c.normalizer.grid_scale, 0.03, "a partial file keeps the preset's grid scale");
    let back = TrainConfig { regularizer: pick.regularizer.clone(), high: pick.high.clone(), pip: pick.pip.clone(), task: pick.task.clone(), ..c };
    assert_eq!(back, pick);
    let rope = TrainConfig::default().with_task(TaskKind::Rope);
    assert_eq!(TrainConfig::from_toml("seed = 3\n", &rope).expect("parses"), TrainConfig { seed: 3, ..rope.clone() }, "rope keeps its own psi, epochs and PIP budget");
}

#[test]
fn a_written_config_reads_back_as_itself_whatever_the_base() {
    for config in [TrainConfig::paper(), TrainConfig::smoke().with(|c| c.regularizer.low_psi = Some(0.5)), TrainConfig::default().with_task(TaskKind::Kitchen)] {
        let text = config.to_toml().expect("encodes");
        assert!(text.starts_with("version = 2\nresolved = true\n"), "{text}");
        // The smoke base sets demo_count; a written file without it means unset.
        assert_eq!(TrainConfig::from_toml(&text, &TrainConfig::smoke()).expect("parses"), config);
    }
}

/// Version-1 files ran the tasks now called `-easy`: their task names follow.
#[test]
fn version_1_task_names_become_the_easy_variants() {
    for (then, now) in [
        ("maze", TaskKind::MazeEasy),
        ("pick", TaskKind::PickEasy),
        ("bin", TaskKind::BinEasy),
        ("hollow", TaskKind::HollowEasy),
        ("rope", TaskKind::RopeFree),
        ("kitchen", TaskKind::KitchenEasy),
    ] {
        let c = TrainConfig::from_toml(&format!("task = \"{then}\"\n"), &TrainConfig::default()).expect("a partial v1 file");
        assert_eq!(c.task.name, now, "{then}");
    }
    // A version-2 file names the task as it is called now.
    let c = TrainConfig::from_toml("version = 2\n[task]\nname = \"maze\"\n", &TrainConfig::default()).expect("v2");
    assert_eq!(c.task.name, TaskKind::Maze);
    // A committed run of the earlier maze reruns on it.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/results/maze/crisp-irl-seed0/config.toml");
    let c = TrainConfig::from_file(&path, &TrainConfig::default()).expect("committed");
    assert_eq!(c.task.name, TaskKind::MazeEasy);
}

#[test]
fn version_1_files_migrate_resolved_and_partial() {
    // A partial version-1 file moves each key to its table.
    let base = TrainConfig::default();
    let c = TrainConfig::from_toml("psi = 0.01\npip_period = 7\nhigh_hindsight_action = true\ndemos = \"d.npz\"\n[pip]\nvariant = \"authors\"\n", &base).expect("parses");
    assert_eq!((c.regularizer.psi, c.pip.period, c.pip.variant), (0.01, 7, PipRule::Authors));
    assert!(c.diagnostics.high_hindsight_action);
    assert_eq!(c.task.demos.as_deref(), Some(Path::new("d.npz")));
    assert_eq!(TrainConfig { regularizer: base.regularizer.clone(), pip: base.pip.clone(), diagnostics: base.diagnostics.clone(), task: base.task.clone(), ..c }, base);
    // A resolved version-1 file from before `grid_scale` keeps the grid unscaled, and from
    // before `train_instances` the paper's 100.
    let mut v1 = toml::Table::new();
    for (k, v) in [
        ("task", "\"pick\""),
        ("method", "\"hier\""),
        ("seed", "5"),
        ("epochs", "30"),
        ("updates_per_epoch", "10"),
        ("batch_size", "64"),
        ("expert_batch", "16"),
        ("replay_capacity", "1000"),
        ("her_k", "4"),
        ("random_eps", "0.2"),
        ("noise_eps", "0.05"),
        ("psi", "0.005"),
        ("rl_weight", "0.001"),
        ("pip_period", "50"),
        ("rpl_window", "9"),
        ("miss_penalty", "-1.0"),
        ("eval_every", "10"),
        ("eval_episodes", "20"),
    ] {
        v1.insert(k.into(), toml::from_str::<toml::Table>(&format!("x = {v}")).expect("value")["x"].clone());
    }
    let tables = "[high]\nhidden = [8]\n[low]\nhidden = [16]\n[discriminator]\nlr = 0.002\n[normalizer]\nclip = 4.0\n[pip]\nvariant = \"paper\"\nreach_budget = 7\n";
    let text = format!("{}{tables}", toml::to_string(&v1).expect("encodes"));
    let c = TrainConfig::from_toml(&text, &TrainConfig::smoke()).expect("a resolved v1 file");
    assert_eq!((c.task.name, c.method, c.seed, c.budget.epochs, c.budget.batch_size), (TaskKind::PickEasy, Method::Hier, 5, 30, 64), "v1 files ran the earlier pick");
    assert_eq!((c.pip.window, c.pip.reach_budget, c.normalizer.clip, c.regularizer.discriminator.lr), (9, 7, 4.0, 0.002));
    assert_eq!((c.normalizer.grid_scale, c.task.train_instances, c.task.demo_count), (1.0, 100, None), "not the smoke base's");
    assert_eq!(c.high.hidden, vec![8]);
    assert_eq!(c.high.action_l2, SacConfig::default().action_l2, "a resolved v1 [high] is read as written, over SacConfig's defaults");
}

#[test]
fn bad_fields_and_versions_are_named() {
    let base = TrainConfig::default();
    for (text, named) in [
        ("psy = 0.01\n", "psy"),
        ("version = 2\n[high]\nhiden = [8]\n", "hiden"),
        ("version = 2\n[regularizer]\npsi = \"much\"\n", "psi"),
        ("psi = 0.01\nepochs = \n", "epochs"),
        ("version = 3\n", "version"),
        ("version = \"two\"\n", "version"),
        ("version = 2\nbatch_size = 8\n", "batch_size"),
        ("version = 2\ndevice = \"tpu\"\n", "device"),
    ] {
        let e = TrainConfig::from_toml(text, &base).expect_err(text);
        assert!(e.to_string().contains(named), "{text:?}: {e}");
    }
    let e = TrainConfig::from_toml("psy = 1\n", &base).expect_err("unknown").in_file(Path::new("runs/a.toml"));
    assert!(e.to_string().starts_with("runs/a.toml: "), "{e}");
    let bad = TrainConfig::default().with(|c| c.budget.batch_size = 0);
    assert_eq!(bad.validate().expect_err("zero batch").field.as_deref(), Some("budget.batch_size"));
    let bad = TrainConfig::default().with(|c| c.regularizer.psi = f32::NAN);
    assert!(bad.validate().expect_err("nan").to_string().starts_with("regularizer.psi: "));
    // A device this build has no backend for is named, with the feature that would add it.
    let gpu = TrainConfig::from_toml("version = 2\ndevice = \"wgpu\"\n", &base).expect("wgpu is a device");
    assert_eq!(gpu.device, Compute::Wgpu);
    if !Compute::Wgpu.is_built() {
        let e = gpu.validate().expect_err("no wgpu backend in this build");
        assert_eq!(e.field.as_deref(), Some("device"));
        assert!(e.to_string().contains("--features wgpu"), "{e}");
    }
}

/// Every `config.toml` the repository holds (each run's resolved config, version 1) loads, and
/// every value it states lands where the migration puts it.
#[test]
fn every_committed_config_loads_with_each_value_in_its_new_place() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut files = Vec::new();
    let mut stack = vec![root.join("docs"), root.join("assets")];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).expect("a folder").flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if path.file_name().is_some_and(|n| n == "config.toml") {
                files.push(path);
            }
        }
    }
    assert!(files.len() > 100, "the committed runs' configs: {}", files.len());
    for path in files {
        let text = std::fs::read_to_string(&path).expect("reads");
        let c = TrainConfig::from_file(&path, &TrainConfig::smoke()).unwrap_or_else(|e| panic!("{e}"));
        let written: toml::Table = toml::from_str(&c.to_toml().expect("encodes")).expect("parses");
        let raw: toml::Table = toml::from_str(&text).expect("parses");
        let migrated = if raw.contains_key("version") { raw } else { v1::migrate(raw).expect("migrates") };
        assert_contained(&migrated, &written, &path.display().to_string());
        assert_eq!(TrainConfig::from_toml(&c.to_toml().expect("encodes"), &TrainConfig::default()).expect("reads back"), c);
    }
}

/// Every value of `part` is in `whole` at the same path.
fn assert_contained(part: &toml::Table, whole: &toml::Table, file: &str) {
    for (k, v) in part {
        match (v, whole.get(k)) {
            (toml::Value::Table(p), Some(toml::Value::Table(w))) => assert_contained(p, w, file),
            // Floats were read into f32 fields: compare them as the run saw them.
            (toml::Value::Float(p), Some(toml::Value::Float(w))) => assert_eq!(*p as f32, *w as f32, "{file}: {k}"),
            (toml::Value::Array(p), Some(toml::Value::Array(w))) if p.iter().chain(w).all(toml::Value::is_float) => {
                let f32s = |a: &toml::value::Array| a.iter().filter_map(toml::Value::as_float).map(|x| x as f32).collect::<Vec<_>>();
                assert_eq!(f32s(p), f32s(w), "{file}: {k}");
            }
            (v, w) => assert_eq!(Some(v), w, "{file}: {k}"),
        }
    }
}

#[test]
fn the_authors_preset_sets_scoring_and_training_choices_only() {
    for (base, task) in [(TrainConfig::default(), TaskKind::Maze), (TrainConfig::paper(), TaskKind::Pick)] {
        let base = base.with_task(task);
        let authors = base.clone().with_preset(Preset::Authors);
        let p = &authors.protocol;
        assert_eq!((p.success_rule, p.low_stop_on_reach, p.random_eps, p.noise_eps), (SuccessRule::Final, false, 0.0, 0.0));
        assert_eq!(p.observation, if task == TaskKind::Pick { ObservationView::Authors9 } else { ObservationView::Full });
        assert_eq!((authors.regularizer.bc_reduction, authors.regularizer.disc_policy_states), (Reduction::Sum, DiscPolicyStates::Replay));
        // Everything else is the base's: networks, batch, budget, the task's settings.
        let undone = TrainConfig {
            protocol: base.protocol.clone(),
            regularizer: RegularizerSettings {
                bc_reduction: base.regularizer.bc_reduction,
                disc_policy_states: base.regularizer.disc_policy_states,
                ..authors.regularizer.clone()
            },
            ..authors.clone()
        };
        assert_eq!(undone, base);
        assert_eq!(authors.validate(), Ok(()));
    }
    // Our protocol is the default.
    let ours = TrainConfig::default();
    assert_eq!(
        (ours.protocol.success_rule, ours.protocol.low_stop_on_reach, ours.regularizer.bc_reduction, ours.regularizer.disc_policy_states),
        (SuccessRule::Ever, true, Reduction::Mean, DiscPolicyStates::Expert)
    );
    assert_eq!(TrainConfig::default().with_preset(Preset::Cpu), TrainConfig::default());
    assert_eq!(TrainConfig::default().with_preset(Preset::Paper), TrainConfig::paper());
}

#[test]
fn a_file_names_its_preset_and_its_own_fields_win() {
    let pick = TrainConfig::default().with_task(TaskKind::Pick);
    let c = TrainConfig::from_toml(
        "version = 2
preset = \"authors\"
[protocol]
noise_eps = 0.1
",
        &pick,
    )
    .expect("parses");
    assert_eq!(c, pick.clone().authors().with(|w| w.protocol.noise_eps = 0.1));
    let both = TrainConfig::from_toml("preset = [\"paper\", \"authors\"]\n", &pick).expect("parses");
    assert_eq!(both, TrainConfig::paper().with_task(TaskKind::Pick).authors());
    // A resolved file is read as written, whatever preset it names.
    let written = pick.to_toml().expect("encodes").replace("resolved = true\n", "resolved = true\npreset = \"authors\"\n");
    assert_eq!(TrainConfig::from_toml(&written, &TrainConfig::default()).expect("parses"), pick);
}

#[test]
fn bad_values_of_the_protocol_fields_are_refused_by_name() {
    for (text, field) in [
        ("preset = \"theirs\"\n", "preset"),
        ("preset = 3\n", "preset"),
        ("[protocol]\nsuccess_rule = \"sometimes\"\n", "success_rule"),
        ("[protocol]\nobservation = \"authors10\"\n", "observation"),
        ("[protocol]\nlow_stop_on_reach = \"yes\"\n", "low_stop_on_reach"),
        ("[regularizer]\nbc_reduction = \"max\"\n", "bc_reduction"),
        ("[regularizer]\ndisc_policy_states = \"agent\"\n", "disc_policy_states"),
    ] {
        let text = format!("version = 2\n{text}");
        let err = TrainConfig::from_toml(&text, &TrainConfig::default()).expect_err(&text).in_file(Path::new("run.toml")).to_string();
        assert!(err.starts_with("run.toml: invalid config: ") && err.contains(field), "{text}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    let err = TrainConfig::default().with(|w| w.protocol.noise_eps = f32::NAN).validate().expect_err("NaN");
    assert_eq!(err.field.as_deref(), Some("protocol.noise_eps"));
    let err = TrainConfig::default().with(|w| w.pip.min_subgoal_step = -0.1).validate().expect_err("negative");
    assert_eq!(err.field.as_deref(), Some("pip.min_subgoal_step"));
}

#[test]
fn the_kitchen_skips_pip_candidates_near_the_previous_subgoal_and_kitchen_easy_does_not() {
    let kitchen = TrainConfig::default().with_task(TaskKind::Kitchen);
    assert_eq!((kitchen.pip.min_subgoal_step, kitchen.pip.variant), (0.4, PipRule::Authors));
    let easy = TrainConfig::default().with_task(TaskKind::KitchenEasy);
    assert_eq!((easy.pip.min_subgoal_step, easy.pip.variant), (0.0, PipRule::Paper));
    assert_eq!(TrainConfig::default().with_task(TaskKind::Maze).pip.min_subgoal_step, 0.0);
    // A resolved file written before the field existed reads as it ran: no skip.
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/results/kitchen/crisp-irl-seed0/config.toml");
    let c = TrainConfig::from_file(&committed, &TrainConfig::default()).expect("committed");
    assert_eq!((c.task.name, c.pip.min_subgoal_step), (TaskKind::KitchenEasy, 0.0));
}

/// A change to a config that validation must refuse.
type Change = Box<dyn Fn(&mut TrainConfig)>;

#[test]
fn validation_bounds_every_learner_and_normalizer_field_by_name() {
    assert_eq!(TrainConfig::default().validate(), Ok(()));
    assert_eq!(TrainConfig::paper().validate(), Ok(()));
    assert_eq!(TrainConfig::smoke().validate(), Ok(()));
    let cases: Vec<(&str, Change)> = vec![
        ("low.hidden", Box::new(|c| c.low.hidden = vec![0])),
        ("high.hidden", Box::new(|c| c.high.hidden = vec![100_000, 100_000])),
        ("low.hidden", Box::new(|c| c.low.hidden = vec![8; 40])),
        ("regularizer.discriminator.hidden", Box::new(|c| c.regularizer.discriminator.hidden = vec![])),
        ("regularizer.discriminator.lr", Box::new(|c| c.regularizer.discriminator.lr = 0.0)),
        ("low.actor_lr", Box::new(|c| c.low.actor_lr = -1e-3)),
        ("high.actor_lr", Box::new(|c| c.high.actor_lr = f64::INFINITY)),
        ("high.critic_lr", Box::new(|c| c.high.critic_lr = f64::NAN)),
        ("low.gamma", Box::new(|c| c.low.gamma = 1.0)),
        ("high.tau", Box::new(|c| c.high.tau = 0.0)),
        ("low.betas", Box::new(|c| c.low.betas = (0.9, 1.5))),
        ("low.alpha", Box::new(|c| c.low.alpha = -0.1)),
        ("high.target_entropy", Box::new(|c| c.high.target_entropy = Some(f32::INFINITY))),
        ("normalizer.raw_clip", Box::new(|c| c.normalizer.raw_clip = -1.0)),
        ("normalizer.clip", Box::new(|c| c.normalizer.clip = f32::NAN)),
        ("normalizer.eps", Box::new(|c| c.normalizer.eps = 0.0)),
        ("budget.batch_size", Box::new(|c| c.budget.batch_size = 10_000_000)),
        ("budget.expert_batch", Box::new(|c| c.budget.expert_batch = 0)),
        ("task.train_instances", Box::new(|c| c.task.train_instances = usize::MAX)),
        ("budget.eval_episodes", Box::new(|c| c.budget.eval_episodes = 0)),
    ];
    for (field, change) in cases {
        let mut c = TrainConfig::default();
        change(&mut c);
        let err = c.validate().expect_err(field);
        assert_eq!(err.field.as_deref(), Some(field), "{err}");
    }
}
