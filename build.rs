//! Records the git commit the binary is built from (`SWARMLENS_COMMIT`), for model cards. When a tracked
//! file that goes into the binary (`src/`, `build.rs`, `Cargo.toml`, `Cargo.lock`) differs from that
//! commit, the value ends in `-dirty`: a card then says that its binary was not built from the commit alone.
use std::process::Command;

/// Standard output of `git args` when it succeeds.
fn git(args: &[&str]) -> Option<String> {
    Command::new("git")
        .args(args)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    let commit = match git(&["rev-parse", "HEAD"]) {
        Some(head) => {
            let changed = git(&[
                "status",
                "--porcelain",
                "--untracked-files=no",
                "--",
                "src",
                "build.rs",
                "Cargo.toml",
                "Cargo.lock",
            ]);
            match changed {
                Some(c) if !c.is_empty() => format!("{head}-dirty"),
                _ => head,
            }
        }
        None => "unknown".into(),
    };
    println!("cargo:rustc-env=SWARMLENS_COMMIT={commit}");
    for p in [
        ".git/HEAD",
        ".git/refs/heads",
        ".git/index",
        "src",
        "build.rs",
        "Cargo.toml",
        "Cargo.lock",
    ] {
        println!("cargo:rerun-if-changed={p}");
    }
}
