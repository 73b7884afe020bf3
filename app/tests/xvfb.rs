//! The real workbench binary in a real (virtual) X window: it starts, draws the PIP stepper
//! after three steps (in the orthographic view, and in the 3-D view drawn by wgpu), saves the
//! window with `--screenshot` and quits; the picture must not be blank. Needs `Xvfb` (CI installs it, see `.ci/setup`); without it the test says so and, under
//! CI (`CI` set), fails.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn have(program: &str) -> bool {
    Command::new("sh").arg("-c").arg(format!("command -v {program}")).stdout(Stdio::null()).status().is_ok_and(|s| s.success())
}

/// Runs the workbench with `args` in a fresh Xvfb until it saves its window with
/// `--screenshot` and quits; the picture. `None` when this machine has no Xvfb (outside CI).
fn screenshot_under_xvfb(args: &[&str]) -> Option<image::RgbaImage> {
    static NEXT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    if !have("Xvfb") {
        assert!(std::env::var_os("CI").is_none(), "CI must install Xvfb (.ci/setup)");
        eprintln!("skipped: no Xvfb on this machine");
        return None;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    // A display nobody holds: no lock file and no socket (a killed Xvfb leaves both behind);
    // each test of this process starts its search elsewhere.
    let free = |n: u32| !std::path::Path::new(&format!("/tmp/.X{n}-lock")).exists() && !std::path::Path::new(&format!("/tmp/.X11-unix/X{n}")).exists();
    let start = 90 + (std::process::id() + 37 * NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)) % 100;
    let display = (0..400).map(|k| 90 + (start - 90 + k) % 400).find(|&n| free(n)).expect("a free X display number");
    let mut xvfb = Command::new("Xvfb")
        .arg(format!(":{display}"))
        .args(["-screen", "0", "1280x800x24", "-nolisten", "tcp"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("Xvfb starts");
    let socket = std::path::PathBuf::from(format!("/tmp/.X11-unix/X{display}"));
    let t0 = Instant::now();
    while !socket.exists() && t0.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let runtime = dir.path().join("xdg");
    std::fs::create_dir_all(&runtime).expect("runtime dir");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&runtime, std::fs::Permissions::from_mode(0o700)).expect("chmod");
    }
    let shot = dir.path().join("window.png");
    let mut app = Command::new(env!("CARGO_BIN_EXE_crisp_workbench"))
        .args(args)
        .arg("--screenshot")
        .arg(&shot)
        .env("DISPLAY", format!(":{display}"))
        .env("XDG_RUNTIME_DIR", &runtime)
        // Keep the user's saved settings out of it.
        .env("HOME", dir.path())
        .env("XDG_DATA_HOME", dir.path().join("data"))
        .env_remove("WAYLAND_DISPLAY")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the workbench starts");
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = app.try_wait().expect("wait") {
            break Some(s);
        }
        if t0.elapsed() > Duration::from_mins(2) {
            let _ = app.kill();
            break None;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let output = app.wait_with_output().expect("output");
    // SIGTERM, so Xvfb removes its lock file and socket (Child::kill would SIGKILL it).
    let _ = Command::new("kill").arg(xvfb.id().to_string()).status();
    let _ = xvfb.wait();
    let log = format!("{}{}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr));
    assert!(status.is_some_and(|s| s.success()), "the workbench {args:?} did not save a screenshot and quit within 120 s: {status:?}\n{log}");
    let image = image::open(&shot).expect("a PNG").to_rgba8();
    assert!(image.width() >= 1000 && image.height() >= 600, "window {}x{}", image.width(), image.height());
    Some(image)
}

/// How many pixels of `image` have each colour.
fn colours(image: &image::RgbaImage) -> std::collections::HashMap<[u8; 4], usize> {
    let mut colors = std::collections::HashMap::new();
    for p in image.pixels() {
        *colors.entry(p.0).or_insert(0usize) += 1;
    }
    colors
}

#[test]
fn the_app_opens_a_window_under_xvfb_and_draws_something() {
    let Some(image) = screenshot_under_xvfb(&["--tab", "pip", "--pip-steps", "3"]) else { return };
    let colors = colours(&image);
    let most = colors.values().copied().max().unwrap_or(0);
    let total = (image.width() * image.height()) as usize;
    assert!(colors.len() > 50, "only {} colours: blank window?", colors.len());
    assert!(most < total * 9 / 10, "one colour covers {most} of {total} pixels: blank window?");
    // The maze's walls (yellow) are on screen: the PIP stepper drew its scene.
    let wall = colors.keys().filter(|c| c[0] > 200 && (170..=195).contains(&c[1]) && c[2] < 80).map(|c| colors[c]).sum::<usize>();
    assert!(wall > 10_000, "maze walls not drawn ({wall} wall pixels)");
}

/// The 3-D view in the real window, where wgpu draws the bodies in a paint callback with a
/// depth buffer (`scene_gpu`): it runs without a wgpu validation error, and the maze walls' lit
/// tops show in the shade `crisp_env::perspective::shade` gives them.
#[test]
fn the_3d_view_draws_the_maze_walls_through_wgpu_under_xvfb() {
    let Some(image) = screenshot_under_xvfb(&["--tab", "pip", "--pip-steps", "3", "--view", "3d"]) else { return };
    let colors = colours(&image);
    // The camera's forward is the same for every scene (only its target and distance differ).
    let camera = crisp_env::perspective::OrbitCamera::for_scene(&crisp_env::TaskKind::Maze.make().scene());
    let shade = crisp_env::perspective::shade([0.0, 0.0, 1.0], camera.forward());
    let top = crisp_env::projection::palette::WALL.map(|c| (f32::from(c) * shade).round() as i32);
    let near = |c: &[u8; 4]| (0..3).all(|i| (i32::from(c[i]) - top[i]).abs() <= 3);
    let lit = colors.iter().filter(|(c, _)| near(c)).map(|(_, n)| n).sum::<usize>();
    assert!(lit > 3_000, "the walls' tops ({top:?}) cover {lit} pixels");
}

/// `--help` lists every task, tab and method; a wrong flag value is refused with the choices
/// (no window is opened for either).
#[test]
fn help_lists_every_task_and_a_bad_flag_value_names_the_choices() {
    let help = Command::new(env!("CARGO_BIN_EXE_crisp_workbench")).arg("--help").output().expect("runs");
    assert!(help.status.success());
    let text = String::from_utf8_lossy(&help.stdout);
    for task in crisp_env::TaskKind::ALL {
        assert!(text.contains(task.name()), "{} missing from\n{text}", task.name());
    }
    for word in ["curriculum", "crisp-irl", "hier-neg", "--screenshot", "--reset"] {
        assert!(text.contains(word), "{word} missing from\n{text}");
    }
    let bad = Command::new(env!("CARGO_BIN_EXE_crisp_workbench")).args(["--task", "mase"]).output().expect("runs");
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("mase") && err.contains("maze-easy"), "{err}");
}
