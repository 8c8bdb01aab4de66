//! Records the git revision (`CRANEPLAN_GIT_REV`) for `craneplan::VERSION`: the
//! environment's `CRANEPLAN_GIT_REV` where set (a container build, which has no `.git`:
//! Dockerfile), else `git rev-parse`; "unknown" outside a git checkout (e.g. a crates.io
//! source tarball).
fn main() {
    let rev = std::env::var("CRANEPLAN_GIT_REV")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| {
            std::process::Command::new("git")
                .args(["rev-parse", "--short=12", "HEAD"])
                .output()
                .ok()
                .filter(|o| o.status.success())
                .and_then(|o| String::from_utf8(o.stdout).ok())
                .map(|s| s.trim().to_string())
                .filter(|s| !s.is_empty())
        })
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=CRANEPLAN_GIT_REV={rev}");
    println!("cargo:rerun-if-env-changed=CRANEPLAN_GIT_REV");
    println!("cargo:rerun-if-changed=../.git/HEAD");
    println!("cargo:rerun-if-changed=../.git/refs/heads");
}
