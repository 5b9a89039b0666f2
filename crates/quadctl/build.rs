//! `quadctl --version` names the git commit it was built from (`QUADCTL_GIT_COMMIT`): the short
//! hash, or `unknown commit` outside a git
//! checkout (a crate from crates.io, a tarball).

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let o = Command::new("git")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    let commit = match git(&["rev-parse", "--short=12", "HEAD"]) {
        // No "-dirty" mark: edits that touch neither HEAD nor the index do not run this script
        // again, so such a mark would go stale.
        Some(h) if !h.is_empty() => format!("commit {h}"),
        _ => "unknown commit".to_string(),
    };
    println!("cargo:rustc-env=QUADCTL_GIT_COMMIT={commit}");
    // Run again when HEAD moves: HEAD itself, the branch's ref and packed-refs (only paths that
    // exist: a missing one would make cargo run the script on every build).
    if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        let mut watch = vec![format!("{dir}/HEAD"), format!("{dir}/packed-refs")];
        if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]) {
            watch.push(format!("{dir}/{r}"));
        }
        for p in watch {
            if std::path::Path::new(&p).exists() {
                println!("cargo:rerun-if-changed={p}");
            }
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
