//! Embeds the git commit the wheel is built from as `VDRONE_GIT_COMMIT` (`vdrone._vdrone.GIT_COMMIT`,
//! the `commit` column of a `vdrone.sweep` table): the full hash of `HEAD`, or `unknown` outside a
//! git checkout (e.g. built from an sdist). Uncommitted changes are not detected.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let commit = git(&["rev-parse", "HEAD"]).filter(|c| !c.is_empty());
    let value = commit.unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=VDRONE_GIT_COMMIT={value}");
    // rebuild when HEAD moves (a commit, a checkout)
    for path in ["HEAD", "logs/HEAD"] {
        if let Some(p) = git(&["rev-parse", "--git-path", path]) {
            println!("cargo:rerun-if-changed={p}");
        }
    }
    println!("cargo:rerun-if-env-changed=VDRONE_GIT_COMMIT");
}
