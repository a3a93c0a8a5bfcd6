//! Shared test helpers: a run instance of its own per test, and the check that a finished
//! run leaves nothing behind.
// Not every test binary uses every helper.
#![allow(dead_code)]

use std::path::PathBuf;

use shm_bridge::Instance;

/// A run instance named `{binary}-{test}-{pid}`, so that test binaries and tests running at
/// the same time never share services.
pub fn instance(binary: &str, test: &str) -> Instance {
    Instance::new(&format!("{binary}-{test}-{}", std::process::id())).expect("valid name")
}

/// Removes the run and checks that none of its files is left.
pub fn finish(run: &Instance) {
    run.remove().expect("cleanup");
    assert_eq!(
        run.leftover_files(),
        Vec::<PathBuf>::new(),
        "files left under {}",
        run.file_prefix()
    );
}
