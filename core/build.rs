//! Records the git revision (`CRANEPLAN_GIT_REV`) for `craneplan::VERSION`: the
//! environment's `CRANEPLAN_GIT_REV` where set (a container build, which has no `.git`:
//! Dockerfile), else `git rev-parse`; "unknown" outside a git checkout (e.g. a crates.io
//! source tarball).
//!
//! Reruns when the checked-out commit changes: on the files git itself resolves `HEAD`
//! through (this worktree's `HEAD`, the branch's ref file and `packed-refs` in the common
//! git directory), so that a commit, a checkout or a worktree stamps its own revision.
use std::path::PathBuf;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    Command::new("git")
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
}

fn main() {
    println!("cargo:rerun-if-env-changed=CRANEPLAN_GIT_REV");
    let rev = std::env::var("CRANEPLAN_GIT_REV")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| {
            if let (Some(dir), Some(common)) =
                (git(&["rev-parse", "--absolute-git-dir"]), git(&["rev-parse", "--git-common-dir"]))
            {
                let (dir, common) = (PathBuf::from(dir), PathBuf::from(common));
                let common =
                    if common.is_absolute() { common } else { std::env::current_dir().ok()?.join(common) };
                // Only files that exist: cargo reruns on every build for a missing one.
                let branch = git(&["symbolic-ref", "-q", "HEAD"]).map(|b| common.join(b));
                for f in
                    [Some(dir.join("HEAD")), Some(common.join("packed-refs")), branch].into_iter().flatten()
                {
                    if f.is_file() {
                        println!("cargo:rerun-if-changed={}", f.display());
                    }
                }
            }
            git(&["rev-parse", "--short=12", "HEAD"])
        })
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=CRANEPLAN_GIT_REV={rev}");
}
