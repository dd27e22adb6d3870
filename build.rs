//! Records the git commit the binary is built from (`VESICLE_GIT_COMMIT`, written into
//! every run file and validation page), or "unknown" outside a git checkout (e.g. a
//! crates.io tarball), with "-dirty" when the sources differ from that commit (a
//! result made by such a binary cannot be reproduced from the commit alone).
//! Reruns when HEAD or the branch it points to moves or a source changes, so the
//! value is never stale.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    let text = String::from_utf8(out.stdout).ok()?;
    (out.status.success() && !text.trim().is_empty()).then(|| text.trim().to_string())
}

fn main() {
    let sources = ["src", "build.rs", "Cargo.toml", "Cargo.lock"];
    let commit = match git(&["rev-parse", "HEAD"]) {
        Some(head) => {
            let mut diff = vec!["diff", "--quiet", "HEAD", "--"];
            diff.extend(sources);
            let clean = Command::new("git")
                .args(&diff)
                .status()
                .is_ok_and(|s| s.success());
            if clean {
                head
            } else {
                format!("{head}-dirty")
            }
        }
        None => "unknown".into(),
    };
    println!("cargo:rustc-env=VESICLE_GIT_COMMIT={commit}");
    // HEAD lives in the (worktree's) git dir, branch refs in the common dir. Only
    // existing files are watched: cargo reruns on every build for a missing one.
    let mut watched = Vec::new();
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        watched.push(format!("{dir}/HEAD"));
    }
    if let Some(common) = git(&["rev-parse", "--git-common-dir"]) {
        if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
            watched.push(format!("{common}/{branch}"));
        }
        watched.push(format!("{common}/packed-refs"));
    }
    for path in watched.iter().filter(|p| std::path::Path::new(p).exists()) {
        println!("cargo:rerun-if-changed={path}");
    }
    for source in sources {
        println!("cargo:rerun-if-changed={source}");
    }
}
