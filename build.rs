//! Embeds the git revision into the binary for the test record.
//!
//! The files watched are found through git itself, so that a worktree
//! (whose `.git` is a file) does not rerun this script on every build: a
//! watched path that does not exist makes cargo rerun it each time.
use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    Command::new("git")
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    let rev = git(&["rev-parse", "--short=12", "HEAD"]).unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=SERVOTEST_GIT_REV={rev}");
    let watched = [
        git(&["rev-parse", "--git-path", "HEAD"]),
        git(&["rev-parse", "--git-path", "refs/heads"]),
        git(&["rev-parse", "--git-path", "packed-refs"]),
    ];
    let mut any = false;
    for path in watched.into_iter().flatten() {
        if Path::new(&path).exists() {
            println!("cargo:rerun-if-changed={path}");
            any = true;
        }
    }
    if !any {
        // Not a git checkout (a source tarball): nothing to watch but this file.
        println!("cargo:rerun-if-changed=build.rs");
    }
}
