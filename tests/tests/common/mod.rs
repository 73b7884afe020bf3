//! Where the tests find the Python peers (numpy, rerun-sdk): the virtual environment that
//! `.ci/setup` makes at `<target dir>/crisp-venv`, found from the build's own target directory,
//! so no variable needs setting. `CRISP_PYTHON` (an interpreter) and `CRISP_RERUN` (a `rerun`
//! binary) override it.

use std::path::PathBuf;

/// The virtual environment `.ci/setup` makes beside the build (`CARGO_TARGET_TMPDIR` is
/// `<target dir>/tmp`).
pub fn venv() -> PathBuf {
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    tmp.parent().map_or_else(|| tmp.join("crisp-venv"), |target| target.join("crisp-venv"))
}

/// The Python interpreter: `CRISP_PYTHON`, else the venv's, else `python3` on PATH.
pub fn python() -> String {
    if let Ok(p) = std::env::var("CRISP_PYTHON") {
        return p;
    }
    let own = venv().join("bin").join("python");
    if own.is_file() { own.display().to_string() } else { "python3".into() }
}

/// The `rerun` binary of the venv's rerun-sdk, if there is one.
#[allow(dead_code)]
pub fn venv_rerun() -> Option<String> {
    let own = venv().join("bin").join("rerun");
    own.is_file().then(|| own.display().to_string())
}

/// What to tell a reader whose Python lacks a package.
pub const INSTALL_HINT: &str = "run `bash scripts/test.sh` (it makes the venv with `.ci/setup`), or set CRISP_PYTHON";
