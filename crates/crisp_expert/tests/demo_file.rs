//! The demo file format: round trips, determinism, and a clear error for every bad file.

use std::io::{Cursor, Read, Write};
use std::path::Path;

use crisp_env::TaskKind;
use crisp_expert::{DemoErrorKind, DemoSet, Episode};

/// The bundled demos. The path is read at run time: cargo sets `CARGO_MANIFEST_DIR` for the
/// test process, and a binary reused from a build cache may come from another checkout.
fn bundled() -> std::path::PathBuf {
    std::path::PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").into())).join("../../assets/demos/maze.npz")
}

/// The spec of the 124-D maze the small sets are made for (`maze-easy`'s).
fn maze_spec() -> crisp_env::EnvSpec {
    TaskKind::MazeEasy.make().spec().clone()
}

fn small_set() -> DemoSet {
    let episode = |layout: u64, len: usize| Episode {
        layout,
        observations: (0..=len).map(|t| (0..124).map(|d| (layout * 1000 + t as u64 * 10) as f32 + d as f32 * 0.5).collect()).collect(),
        achieved_goals: (0..=len).map(|t| vec![t as f32, 1.0, 2.0]).collect(),
        desired_goals: (0..=len).map(|_| vec![0.5, 0.25, 0.05]).collect(),
        actions: (0..len).map(|t| vec![t as f32 * 0.1, -0.5, 0.0, 1.0]).collect(),
    };
    DemoSet {
        task: "maze-easy".into(),
        generator: "test".into(),
        generator_seed: 42,
        obs_dim: 124,
        goal_dim: 3,
        action_dim: 4,
        episodes: vec![episode(3, 5), episode(7, 2), episode(9, 8)],
    }
}

/// Rewrites one array of an `.npz` file (or drops it with `None`).
fn replace_array(bytes: &[u8], name: &str, with: Option<&[u8]>) -> Vec<u8> {
    let mut zin = zip::ZipArchive::new(Cursor::new(bytes)).expect("valid zip");
    let mut zout = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default();
    for i in 0..zin.len() {
        let mut f = zin.by_index(i).expect("entry");
        let fname = f.name().to_owned();
        let mut data = Vec::new();
        f.read_to_end(&mut data).expect("read");
        if fname == format!("{name}.npy") {
            match &with {
                Some(new) => data = new.to_vec(),
                None => continue,
            }
        }
        zout.start_file(fname, opts).expect("start");
        zout.write_all(&data).expect("write");
    }
    zout.finish().expect("finish").into_inner()
}

fn npy_f32(values: &[f32], shape: &[u64]) -> Vec<u8> {
    use npyz::WriterBuilder;
    let mut buf = Vec::new();
    let mut w = npyz::WriteOptions::new().default_dtype().shape(shape).writer(&mut buf).begin_nd().expect("begin");
    w.extend(values.iter().copied()).expect("data");
    w.finish().expect("finish");
    buf
}

fn npy_i64(values: &[i64], shape: &[u64]) -> Vec<u8> {
    use npyz::WriterBuilder;
    let mut buf = Vec::new();
    let mut w = npyz::WriteOptions::new().default_dtype().shape(shape).writer(&mut buf).begin_nd().expect("begin");
    w.extend(values.iter().copied()).expect("data");
    w.finish().expect("finish");
    buf
}

fn load_err(bytes: &[u8]) -> crisp_expert::DemoError {
    DemoSet::from_npz_bytes("bad.npz", bytes, Some(&maze_spec())).expect_err("a bad file is an error")
}

#[test]
fn round_trip_through_a_file() {
    let set = small_set();
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("demos.npz");
    set.save(&path).expect("save");
    let back = DemoSet::load(&path, Some(&maze_spec())).expect("load");
    assert_eq!(back, set);
    // No temporary file is left behind.
    assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 1);
}

#[test]
fn same_seed_gives_identical_bytes() {
    let a = crisp_expert::generate(TaskKind::Maze, 12, 5, &|_, _| {}).demos.to_npz_bytes().expect("encode");
    let b = crisp_expert::generate(TaskKind::Maze, 12, 5, &|_, _| {}).demos.to_npz_bytes().expect("encode");
    assert_eq!(a, b);
    let c = crisp_expert::generate(TaskKind::Maze, 12, 6, &|_, _| {}).demos.to_npz_bytes().expect("encode");
    assert_ne!(a, c, "another seed gives other demos");
}

#[test]
fn demos_over_more_instances_stay_on_training_layouts_and_keep_the_first_hundred() {
    use crisp_env::Split;
    // The default cycle is the paper's 100 layouts; `instances` only changes attempts past it.
    for k in [0, 7, 99, 100, 250] {
        assert_eq!(crisp_expert::instance_of(k, crisp_expert::DEFAULT_INSTANCES), k % 100);
    }
    let layouts: Vec<u64> = (0..1000).map(|k| crisp_expert::instance_of(k, 1000)).collect();
    assert_eq!(layouts[99], 99);
    assert_eq!(layouts[100], 300, "the next training block");
    assert_eq!(layouts.iter().collect::<std::collections::HashSet<_>>().len(), 1000, "1000 distinct instances");
    for &l in &layouts {
        assert_eq!(Split::class_of(l), 0, "instance {l} is not a training layout");
        assert!(!Split::Test.range().contains(&l) && !Split::Validation.range().contains(&l));
    }
    // On maze-easy, whose expert never fails: a failed attempt is replaced by the next one.
    let wide = crisp_expert::generate_over(TaskKind::MazeEasy, 102, 0, 1000, &|_, _| {});
    let base = crisp_expert::generate(TaskKind::MazeEasy, 100, 0, &|_, _| {});
    assert!(wide.failures.is_empty(), "{:?}", wide.failures);
    assert_eq!(wide.demos.episodes[..100], base.demos.episodes[..], "the first 100 demos are the default file's");
    assert_eq!(wide.demos.episodes[100].layout, 300);
    assert_eq!(wide.demos.episodes[101].layout, 301);
    assert_ne!(wide.demos.episodes[100].observations[0], base.demos.episodes[0].observations[0], "a new maze, not layout 0 again");
}

/// A bundled demo file of `task`.
fn bundled_of(task: TaskKind) -> std::path::PathBuf {
    bundled().with_file_name(format!("{task}.npz"))
}

#[test]
fn bundled_files_are_what_the_documented_command_makes() {
    // `crisp demos --task T --count 100 --seed 0 --out assets/demos/T.npz` for T = maze, pick,
    // bin, hollow, their -easy variants and maze-small; the kitchen's and kitchen-easy's with
    // `--count 28`, the paper's number of kitchen demos. An expert may fail on a few instances
    // (the faithful maze's on one of the first 100); failed attempts are replaced by further
    // ones.
    let tasks =
        [TaskKind::Maze, TaskKind::Pick, TaskKind::Bin, TaskKind::Hollow, TaskKind::MazeEasy, TaskKind::PickEasy, TaskKind::BinEasy, TaskKind::HollowEasy, TaskKind::MazeSmall];
    for (task, count) in tasks.map(|t| (t, 100)).into_iter().chain([(TaskKind::Kitchen, 28), (TaskKind::KitchenEasy, 28)]) {
        let generated = crisp_expert::generate(task, count, 0, &|_, _| {});
        assert!(generated.failures.len() <= count / 20, "{task}: {:?}", generated.failures);
        assert_eq!(generated.demos.episodes.len(), count);
        let bytes = generated.demos.to_npz_bytes().expect("encode");
        let bundled = std::fs::read(bundled_of(task)).expect("bundled demos");
        assert!(bytes == bundled, "assets/demos/{task}.npz is stale: regenerate it with the command above");
    }
}

#[test]
fn the_faithful_demos_fill_the_horizon_and_the_easy_ones_do_not() {
    // The targets of docs/results/fidelity.md: median active length (to the last motion above
    // 2 mm) at least 60 % of T, every demo at least 4 windows of c.
    for task in [TaskKind::Maze, TaskKind::Pick, TaskKind::Bin, TaskKind::Hollow, TaskKind::MazeEasy, TaskKind::PickEasy, TaskKind::BinEasy, TaskKind::HollowEasy] {
        let spec = task.make().spec().clone();
        let set = DemoSet::load(bundled_of(task), Some(&spec)).expect("bundled demos load");
        let report = crisp_expert::LengthReport::of(&set, spec.max_episode_steps, spec.low_level_horizon);
        if task.is_easy() {
            assert!(report.median_fill() < 0.25, "{task}: {:?}", report.lines());
        } else {
            assert!(report.median_fill() >= 0.6, "{task}: {:?}", report.lines());
            assert!(report.min_windows() >= 4.0, "{task}: {:?}", report.lines());
            assert!(report.steps.iter().all(|&n| n == spec.max_episode_steps), "{task}: the expert acts until T");
        }
    }
    // The kitchen's target is the authors' demos' length (28 demos, median 113 steps), not a
    // fill: its T of 280 is D4RL's, longer than the two subtasks need.
    let spec = TaskKind::Kitchen.make().spec().clone();
    let set = DemoSet::load(bundled_of(TaskKind::Kitchen), Some(&spec)).expect("bundled demos load");
    let report = crisp_expert::LengthReport::of(&set, spec.max_episode_steps, spec.low_level_horizon);
    let median = report.active[report.active.len() / 2];
    assert!((100..=130).contains(&median), "kitchen: {:?}", report.lines());
    assert!(report.min_windows() >= 4.0 && report.steps.iter().all(|&n| n == 280), "kitchen: {:?}", report.lines());
    let easy = TaskKind::KitchenEasy.make().spec().clone();
    let set = DemoSet::load(bundled_of(TaskKind::KitchenEasy), Some(&easy)).expect("bundled demos load");
    assert!(crisp_expert::LengthReport::of(&set, easy.max_episode_steps, easy.low_level_horizon).median_fill() < 0.25);
    // maze-small fills the horizon at the median too; its demos whose goal is a cell or two
    // from the start move under 2 mm a step throughout (at its scale a 2 mm step is 4 % of a
    // cell), so its shortest count no window by that rule.
    let small = TaskKind::MazeSmall.make().spec().clone();
    let set = DemoSet::load(bundled_of(TaskKind::MazeSmall), Some(&small)).expect("bundled demos load");
    let report = crisp_expert::LengthReport::of(&set, small.max_episode_steps, small.low_level_horizon);
    assert!(report.median_fill() >= 0.6 && report.steps.iter().all(|&n| n == small.max_episode_steps), "maze-small: {:?}", report.lines());
}

#[test]
fn every_bundled_demo_reaches_its_goal_when_replayed() {
    for task in [TaskKind::Maze, TaskKind::MazeSmall] {
        let mut env = task.make();
        let set = DemoSet::load(bundled_of(task), Some(env.spec())).expect("bundled demos load");
        assert_eq!(set.episodes.len(), 100);
        for (i, e) in set.episodes.iter().enumerate() {
            let r = crisp_expert::replay(env.as_mut(), e).expect("replay");
            assert!(r.success, "{task}: demo {i} ends {} m from its goal", r.final_distance);
            assert!(r.max_state_error <= 1e-4, "{task}: demo {i} drifts {}", r.max_state_error);
        }
    }
}

#[test]
fn reset_to_any_demo_state_reproduces_the_rest_of_the_demo() {
    for task in [TaskKind::Maze, TaskKind::MazeSmall] {
        reset_reproduces(task);
    }
}

fn reset_reproduces(task: TaskKind) {
    let mut env = task.make();
    let set = DemoSet::load(bundled_of(task), Some(env.spec())).expect("bundled demos load");
    let mut checked = 0;
    for e in set.episodes.iter().take(30) {
        for k in (0..e.len()).step_by(9) {
            env.reset_to_state(&e.observations[k], &e.desired_goals[k]).expect("demo states are feasible");
            for t in k..e.len() {
                let next = env.step(&e.actions[t]).expect("valid").obs.observation;
                let err = next.iter().zip(&e.observations[t + 1]).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
                assert!(err <= 1e-4, "{task}: layout {} from step {k}: step {t} off by {err}", e.layout);
            }
            checked += 1;
        }
    }
    assert!(checked > 100);
}

#[test]
fn reset_to_a_moving_table_top_demo_state_continues_the_demo() {
    // The gripper's lag lives in the observation (its velocity), so a reset to a state in the
    // middle of a move continues the demo. The gripper's motion is exact; the object resting
    // on the table has its contacts rebuilt, not restored (rapier's warm start is not in the
    // observation), which moves the rest of the demo by up to 0.1 mm (bin) and 5.6 mm (hollow,
    // whose ring rests on four boxes) on these demos.
    for (task, tolerance) in [(TaskKind::Pick, 1e-4), (TaskKind::Bin, 2e-4), (TaskKind::Hollow, 1e-2)] {
        let mut env = task.make();
        let set = DemoSet::load(bundled_of(task), Some(env.spec())).expect("bundled demos load");
        let mut worst = 0.0f32;
        for e in set.episodes.iter().take(4) {
            for k in [1, 2, 3] {
                env.reset_to_state(&e.observations[k], &e.desired_goals[k]).expect("demo states are feasible");
                for t in k..e.len() {
                    let next = env.step(&e.actions[t]).expect("valid").obs.observation;
                    worst = worst.max(next[..9].iter().zip(&e.observations[t + 1]).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max));
                }
            }
        }
        assert!(worst <= tolerance, "{task}: {worst}");
    }
}

fn assert_kind(err: &crisp_expert::DemoError, pred: impl Fn(&DemoErrorKind) -> bool, what: &str) {
    assert!(pred(&err.kind), "{what}: got {err}");
    assert!(err.to_string().starts_with("bad.npz: "), "the error names the file: {err}");
}

#[test]
fn empty_and_truncated_files_are_clear_errors() {
    assert_kind(&load_err(&[]), |k| matches!(k, DemoErrorKind::Empty(_)), "zero bytes");
    let good = small_set().to_npz_bytes().expect("encode");
    for cut in [10, good.len() / 2, good.len() - 5] {
        assert_kind(&load_err(&good[..cut]), |k| matches!(k, DemoErrorKind::NotAnArchive(_)), "truncated");
    }
    assert_kind(&load_err(b"this is not a zip file at all"), |k| matches!(k, DemoErrorKind::NotAnArchive(_)), "garbage");
    let mut no_episodes = small_set();
    no_episodes.episodes.clear();
    assert!(matches!(no_episodes.to_npz_bytes(), Err(DemoErrorKind::Empty(_))));
    let no_rows = replace_array(&good, "lengths", Some(&npy_i64(&[], &[0])));
    assert_kind(&load_err(&no_rows), |k| matches!(k, DemoErrorKind::Empty(_)) || matches!(k, DemoErrorKind::BadArray { .. }), "no episodes");
}

#[test]
fn missing_arrays_wrong_task_and_wrong_dimensions_are_clear_errors() {
    let good = small_set().to_npz_bytes().expect("encode");
    let missing = replace_array(&good, "actions", None);
    assert_kind(&load_err(&missing), |k| matches!(k, DemoErrorKind::MissingArray(n) if n == "actions"), "missing");

    let mut other = small_set();
    other.task = "rope".into();
    let err = load_err(&other.to_npz_bytes().expect("encode"));
    assert_kind(&err, |k| matches!(k, DemoErrorKind::WrongTask { found, .. } if found == "rope"), "wrong task");

    let mut thin = small_set();
    thin.obs_dim = 10;
    for e in &mut thin.episodes {
        e.observations.iter_mut().for_each(|o| o.truncate(10));
    }
    let err = load_err(&thin.to_npz_bytes().expect("encode"));
    assert_kind(&err, |k| matches!(k, DemoErrorKind::WrongDimension { found: 10, expected: 124, .. }), "wrong obs dim");

    // Shapes that disagree with each other.
    let bad_shape = replace_array(&good, "observations", Some(&npy_f32(&[0.0; 3 * 4 * 124], &[3, 4, 124])));
    assert_kind(&load_err(&bad_shape), |k| matches!(k, DemoErrorKind::BadArray { name, .. } if name == "observations"), "bad shape");
    let wrong_dtype = replace_array(&good, "lengths", Some(&npy_f32(&[5.0, 2.0, 8.0], &[3])));
    assert_kind(&load_err(&wrong_dtype), |k| matches!(k, DemoErrorKind::BadArray { name, .. } if name == "lengths"), "wrong dtype");
    let too_long = replace_array(&good, "lengths", Some(&npy_i64(&[5, 2, 99], &[3])));
    assert_kind(&load_err(&too_long), |k| matches!(k, DemoErrorKind::BadLength { episode: 2, length: 99, .. }), "bad length");
    let version = replace_array(&good, "format_version", Some(&npy_i64(&[7], &[])));
    assert_kind(&load_err(&version), |k| matches!(k, DemoErrorKind::UnsupportedVersion(7)), "version");
}

#[test]
fn nan_and_infinite_values_are_clear_errors() {
    let set = small_set();
    let good = set.to_npz_bytes().expect("encode");
    let (n, t) = (3u64, set.max_len() as u64);
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut obs = vec![0.0f32; (n * (t + 1) * 124) as usize];
        obs[((t + 1) * 124 + 124 + 3) as usize] = bad; // episode 1, step 1
        let file = replace_array(&good, "observations", Some(&npy_f32(&obs, &[n, t + 1, 124])));
        let err = load_err(&file);
        assert_kind(&err, |k| matches!(k, DemoErrorKind::NotFinite { episode: 1, step: 1, .. }), "non-finite observation");
    }
    // Padding past an episode's end is not data: a NaN there is ignored.
    let mut obs = vec![0.0f32; (n * (t + 1) * 124) as usize];
    obs[((t + 1) * 124 + 7 * 124) as usize] = f32::NAN; // episode 1 (length 2), step 7
    let file = replace_array(&good, "observations", Some(&npy_f32(&obs, &[n, t + 1, 124])));
    assert!(DemoSet::from_npz_bytes("pad.npz", &file, Some(&maze_spec())).is_ok());
    // Writing refuses non-finite values too.
    let mut nan = small_set();
    nan.episodes[0].actions[1][0] = f32::NAN;
    assert!(matches!(nan.to_npz_bytes(), Err(DemoErrorKind::NotFinite { .. })));
}

#[test]
fn a_missing_file_names_itself() {
    let err = DemoSet::load(Path::new("/definitely/not/here.npz"), None).expect_err("missing");
    assert!(err.to_string().contains("/definitely/not/here.npz"), "{err}");
}

#[test]
fn the_task_of_a_file_is_read_without_its_arrays() {
    let bytes = std::fs::read(bundled()).expect("bundled demos");
    assert_eq!(crisp_expert::DemoSet::task_of_npz_bytes("maze.npz", &bytes).expect("a demo file"), "maze");
    let err = crisp_expert::DemoSet::task_of_npz_bytes("junk.npz", b"not a zip").expect_err("junk");
    assert!(err.to_string().contains("junk.npz"), "{err}");
}

/// A `.npy` array with any header dictionary, as a crafted file would hold.
fn npy_raw(dict: &str, payload: &[u8]) -> Vec<u8> {
    let mut header = dict.to_owned();
    while !(10 + header.len() + 1).is_multiple_of(64) {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&u16::try_from(header.len()).expect("short header").to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(payload);
    out
}

#[test]
fn crafted_shapes_are_clear_errors_not_panics_or_huge_allocations() {
    let good = small_set().to_npz_bytes().expect("encode");
    // The header parser of the file must agree with the writer's on a well-formed array.
    let plain = npy_raw("{'descr': '<f4', 'fortran_order': False, 'shape': (3,), }", &[0; 12]);
    let file = replace_array(&good, "lengths", Some(&plain));
    assert_kind(&load_err(&file), |k| matches!(k, DemoErrorKind::BadArray { name, .. } if name == "lengths"), "f32 lengths");

    let cases = [
        // The product of the dimensions overflows 64 bits.
        ("observations", "{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 4294967296, 2), }", "overflows"),
        // A zero dimension makes no values, but the others still must not overflow.
        ("observations", "{'descr': '<f4', 'fortran_order': False, 'shape': (0, 9223372036854775808, 4), }", "overflows"),
        // Plausible shapes with nothing behind them.
        ("observations", "{'descr': '<f4', 'fortran_order': False, 'shape': (1000000, 1000, 1000), }", "bytes follow"),
        // No values, any T: T + 1 must not overflow.
        ("actions", "{'descr': '<f4', 'fortran_order': False, 'shape': (1, 18446744073709551615, 0), }", "too large"),
        ("actions", "{'descr': '<f4', 'fortran_order': False, 'shape': (1, -1, 4), }", "not a size"),
        ("actions", "{'descr': '<f4', 'fortran_order': False, }", "no 'shape'"),
    ];
    for (array, dict, says) in cases {
        let file = replace_array(&good, array, Some(&npy_raw(dict, &[])));
        let err = load_err(&file);
        assert_kind(&err, |k| matches!(k, DemoErrorKind::BadArray { name, .. } if name == array), dict);
        assert!(err.to_string().contains(says), "{dict}: {err}");
    }
    // An `actions` of shape (1, 2^64-1, 0) with lengths and every other array to match.
    let mut file = good.clone();
    for (name, npy) in [
        ("lengths", npy_i64(&[1], &[1])),
        ("layout", npy_i64(&[0], &[1])),
        ("actions", npy_raw("{'descr': '<f4', 'fortran_order': False, 'shape': (1, 18446744073709551615, 0), }", &[])),
    ] {
        file = replace_array(&file, name, Some(&npy));
    }
    let err = load_err(&file);
    assert!(err.to_string().contains("too large"), "{err}");
}

#[test]
fn an_archive_that_unpacks_to_far_more_than_its_size_is_refused() {
    // 300 MB of zeros deflate to well under 1 MB: a zip bomb in miniature.
    let good = small_set().to_npz_bytes().expect("encode");
    let zeros = vec![0_u8; 300 << 20];
    let mut zout = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let mut zin = zip::ZipArchive::new(Cursor::new(&good[..])).expect("zip");
    for i in 0..zin.len() {
        let mut f = zin.by_index(i).expect("entry");
        let name = f.name().to_owned();
        let mut data = Vec::new();
        f.read_to_end(&mut data).expect("read");
        let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        zout.start_file(name.as_str(), opts).expect("start");
        zout.write_all(if name == "observations.npy" { &zeros } else { &data }).expect("write");
    }
    let bomb = zout.finish().expect("finish").into_inner();
    drop(zeros);
    assert!(bomb.len() < 2 << 20, "the bomb is small: {} bytes", bomb.len());
    let err = load_err(&bomb);
    assert_kind(&err, |k| matches!(k, DemoErrorKind::NotAnArchive(_)), "bomb");
    assert!(err.to_string().contains("unpacks to more than"), "{err}");
    // The bundled files unpack well within the budget.
    assert!(DemoSet::load(bundled(), None).is_ok());
}
