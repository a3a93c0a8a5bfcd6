//! Build script: stamps the build with `git describe --always --dirty` (or `unknown`
//! outside a git checkout), which recordings carry as their build id
//! (`teleop::recording::format::BuildId`).

use std::process::Command;

fn main() {
    let describe = Command::new("git")
        .args(["describe", "--always", "--dirty"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=TELEOP_GIT_DESCRIBE={describe}");
}
