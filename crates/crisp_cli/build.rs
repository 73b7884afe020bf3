//! Bakes the commit this binary is built from into it (`CRISP_GIT_COMMIT`, `-dirty` when
//! tracked files had changes), for the provenance of sweep results; `unknown` outside a git
//! checkout.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let o = Command::new("git").args(args).output().ok()?;
    o.status.success().then(|| String::from_utf8_lossy(&o.stdout).trim().to_owned())
}

fn main() {
    let commit = git(&["rev-parse", "HEAD"])
        .map_or_else(|| "unknown".to_owned(), |c| if git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty()) { format!("{c}-dirty") } else { c });
    println!("cargo:rustc-env=CRISP_GIT_COMMIT={commit}");
    // Rebuilt when HEAD moves or the index changes (a commit, a checkout); a path that does not
    // exist would rerun this script on every build, so only existing ones are named.
    if let Some(git_dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        for f in ["HEAD", "index"] {
            let p = std::path::Path::new(&git_dir).join(f);
            if p.exists() {
                println!("cargo:rerun-if-changed={}", p.display());
            }
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
