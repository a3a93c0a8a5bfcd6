//! One run's namespace: the service-name prefix, the iceoryx2 file prefix, and the cleanup
//! of what a run (or a crashed earlier run) leaves in `/dev/shm` and the iceoryx2 root.
//!
//! An instance named `NAME` puts its services at `NAME/master_cmd`, `NAME/slave_state`, ...
//! and every file iceoryx2 creates for them (shared memory in `/dev/shm`, node and service
//! records under `/tmp/iceoryx2`) starts with `teleop.NAME_`. Two instances share nothing,
//! and "nothing left behind" is a directory listing: [`Instance::leftover_files`].
//!
//! ```
//! use shm_bridge::Instance;
//! let run = Instance::new("doc-instance").expect("valid name");
//! assert_eq!(run.service_name("master_cmd"), "doc-instance/master_cmd");
//! assert_eq!(run.file_prefix(), "teleop.doc-instance_");
//! assert!(Instance::new("has/slash").is_err());
//! ```
use std::path::{Path, PathBuf};

use iceoryx2::config::Config;
use iceoryx2::prelude::*;

use crate::BridgeError;

/// Longest instance name; keeps every iceoryx2 file name well below 255 bytes.
pub const MAX_INSTANCE_NAME_LEN: usize = 64;

/// The iceoryx2 file-name prefix of every instance: `teleop.<name>_`.
const FAMILY_PREFIX: &str = "teleop.";
/// Files of an instance without any node are left alone this long (see [`cleanup_stale_runs`]).
const STARTUP_GRACE: std::time::Duration = std::time::Duration::from_secs(10);
/// Where iceoryx2 puts POSIX shared memory on Linux.
const SHM_DIR: &str = "/dev/shm";

/// The namespace of one run. Cheap to clone; every process of the run builds it from the
/// same name (`--instance NAME`).
#[derive(Clone, Debug)]
pub struct Instance {
    name: String,
    prefix: String,
    config: Config,
}

/// What a cleanup did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Dead nodes (of crashed processes) whose resources iceoryx2 removed.
    pub dead_nodes_removed: u64,
    /// Dead nodes iceoryx2 could not remove (permissions, or being cleaned by another process).
    pub dead_nodes_failed: u64,
    /// Files removed by the bridge after iceoryx2's cleanup (the per-instance node counter
    /// segment that iceoryx2 keeps by design, and files of runs without any node left).
    pub files_removed: u64,
    /// The instances whose leftovers were touched.
    pub instances: Vec<String>,
}

impl CleanupReport {
    fn absorb(&mut self, other: CleanupReport) {
        self.dead_nodes_removed += other.dead_nodes_removed;
        self.dead_nodes_failed += other.dead_nodes_failed;
        self.files_removed += other.files_removed;
        for name in other.instances {
            if !self.instances.contains(&name) {
                self.instances.push(name);
            }
        }
    }
}

impl core::fmt::Display for CleanupReport {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} dead node(s) cleaned up, {} failed, {} stale file(s) removed",
            self.dead_nodes_removed, self.dead_nodes_failed, self.files_removed
        )?;
        if !self.instances.is_empty() {
            write!(f, " (instances: {})", self.instances.join(", "))?;
        }
        Ok(())
    }
}

impl Instance {
    /// The instance `name`: 1 to [`MAX_INSTANCE_NAME_LEN`] characters from `A-Z a-z 0-9 -`.
    pub fn new(name: &str) -> Result<Self, BridgeError> {
        let invalid = |reason| BridgeError::InvalidInstanceName {
            name: name.to_owned(),
            reason,
        };
        if name.is_empty() {
            return Err(invalid("it is empty"));
        }
        if name.len() > MAX_INSTANCE_NAME_LEN {
            return Err(invalid("it is too long"));
        }
        if !name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-') {
            return Err(invalid(
                "it contains a character other than A-Z a-z 0-9 '-'",
            ));
        }
        let prefix = format!("{FAMILY_PREFIX}{name}_");
        let mut config = Config::default();
        config.global.prefix = FileName::new(prefix.as_bytes())
            .map_err(|_| invalid("iceoryx2 rejects it as a file-name prefix"))?;
        // Explicit, so that a machine-wide iceoryx2 config file cannot change them.
        config.global.node.cleanup_dead_nodes_on_creation = true;
        config.global.node.cleanup_dead_nodes_on_destruction = true;
        config.global.service.cleanup_dead_nodes_on_open = true;
        Ok(Self {
            name: name.to_owned(),
            prefix,
            config,
        })
    }

    /// A fresh name for this launch: `teleop-<pid>-<CLOCK_MONOTONIC ns>`.
    pub fn unique() -> Self {
        let name = format!("teleop-{}-{}", std::process::id(), crate::monotonic_ns());
        Self::new(&name).expect("pid and clock digits form a valid instance name")
    }

    /// The instance name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The full service name of `stream`: `<name>/<stream>`.
    pub fn service_name(&self, stream: &str) -> String {
        format!("{}/{stream}", self.name)
    }

    /// The prefix of every file iceoryx2 creates for this instance: `teleop.<name>_`.
    pub fn file_prefix(&self) -> &str {
        &self.prefix
    }

    /// The iceoryx2 configuration of this instance (file prefix, cleanup flags), for code
    /// that talks to iceoryx2 directly (the bare-iceoryx2 benchmark, tools).
    pub fn iceoryx2_config(&self) -> &Config {
        &self.config
    }

    /// Every file of this instance still in `/dev/shm` or under the iceoryx2 root
    /// (`/tmp/iceoryx2`). Empty after a clean shutdown followed by [`Instance::remove`].
    pub fn leftover_files(&self) -> Vec<PathBuf> {
        let mut found = Vec::new();
        collect_prefixed(Path::new(SHM_DIR), &self.prefix, false, &mut found);
        collect_prefixed(&self.root_dir(), &self.prefix, true, &mut found);
        found
    }

    /// Removes what is left of this instance once all of its processes have ended: first
    /// iceoryx2's dead-node cleanup (for processes that crashed or were killed), then, if no
    /// node of the instance is left, the files iceoryx2 keeps by design (its per-prefix node
    /// counter segment in `/dev/shm`). Safe to call repeatedly; does nothing to the files
    /// of a node that is still alive.
    pub fn remove(&self) -> Result<CleanupReport, BridgeError> {
        let mut report = self.cleanup_dead_nodes();
        if self.node_count() == 0 {
            report.files_removed = self.remove_files()?;
        }
        if report.dead_nodes_removed + report.dead_nodes_failed + report.files_removed > 0 {
            report.instances.push(self.name.clone());
        }
        Ok(report)
    }

    fn remove_files(&self) -> Result<u64, BridgeError> {
        let mut removed = 0;
        for path in self.leftover_files() {
            match std::fs::remove_file(&path) {
                Ok(()) => removed += 1,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => {
                    return Err(BridgeError::Cleanup {
                        path: path.display().to_string(),
                        cause: e.to_string(),
                    });
                }
            }
        }
        Ok(removed)
    }

    /// Whether every file of the instance was last modified more than `age` ago.
    fn files_older_than(&self, age: std::time::Duration) -> bool {
        self.leftover_files().iter().all(|p| {
            std::fs::metadata(p)
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|elapsed| elapsed > age)
        })
    }

    /// iceoryx2's dead-node cleanup for this instance: removes the resources of nodes whose
    /// process no longer exists.
    pub(crate) fn cleanup_dead_nodes(&self) -> CleanupReport {
        let state = Node::<ipc::Service>::try_cleanup_dead_nodes(&self.config);
        CleanupReport {
            dead_nodes_removed: state.cleanups,
            dead_nodes_failed: state.failed_cleanups,
            files_removed: 0,
            instances: Vec::new(),
        }
    }

    /// Nodes of this instance iceoryx2 still knows about (alive, dead or inaccessible).
    fn node_count(&self) -> usize {
        let mut count = 0;
        // A listing failure (root directory missing) means there are no nodes.
        let _ = Node::<ipc::Service>::list(&self.config, |_| {
            count += 1;
            CallbackProgression::Continue
        });
        count
    }

    fn root_dir(&self) -> PathBuf {
        PathBuf::from(self.config.global.root_path().to_string())
    }
}

/// Cleans up after earlier runs that crashed: for every instance that has files in
/// `/dev/shm` or the iceoryx2 root, runs iceoryx2's dead-node cleanup, and removes the
/// instance's remaining files if no node of it is left (and either dead nodes were just
/// cleaned, or its files are older than 10 s, so a run starting at the same moment is not
/// touched). Instances with a live process are only cleaned of their dead nodes. Call once
/// at startup, before creating the node; the report says what was removed.
pub fn cleanup_stale_runs() -> CleanupReport {
    let mut names: Vec<String> = Vec::new();
    let mut files = Vec::new();
    collect_prefixed(Path::new(SHM_DIR), FAMILY_PREFIX, false, &mut files);
    if let Ok(any) = Instance::new("x") {
        collect_prefixed(&any.root_dir(), FAMILY_PREFIX, true, &mut files);
    }
    for path in files {
        let Some(file) = path.file_name().and_then(|f| f.to_str()) else {
            continue;
        };
        let Some(name) = file
            .strip_prefix(FAMILY_PREFIX)
            .and_then(|rest| rest.split_once('_'))
            .map(|(name, _)| name.to_owned())
        else {
            continue;
        };
        if !names.contains(&name) {
            names.push(name);
        }
    }
    let mut report = CleanupReport::default();
    for name in names {
        let Ok(instance) = Instance::new(&name) else {
            continue;
        };
        let mut r = instance.cleanup_dead_nodes();
        // Remove the files only when no node is left, and either this cleanup found the
        // run's dead nodes (it crashed) or the files are old: a run that is starting right
        // now has its node-counter segment for a moment before its first node exists.
        if instance.node_count() == 0
            && (r.dead_nodes_removed > 0 || instance.files_older_than(STARTUP_GRACE))
        {
            r.files_removed = instance.remove_files().unwrap_or(0);
        }
        if r.dead_nodes_removed + r.dead_nodes_failed + r.files_removed > 0 {
            r.instances.push(name);
        }
        report.absorb(r);
    }
    report
}

/// Files under `dir` (recursively if asked) whose name starts with `prefix`.
fn collect_prefixed(dir: &Path, prefix: &str, recursive: bool, found: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let is_dir = entry.file_type().map(|t| t.is_dir()).unwrap_or(false);
        if is_dir {
            if recursive {
                collect_prefixed(&path, prefix, true, found);
            }
        } else if entry
            .file_name()
            .to_str()
            .is_some_and(|n| n.starts_with(prefix))
        {
            found.push(path);
        }
    }
}
