//! The one `pre_exec` of the children this crate starts: a child dies with its parent.
//!
//! `teleop run` starts the plant, controller and master, and `teleop soak` starts
//! `teleop run`; each child gets `PR_SET_PDEATHSIG = SIGTERM`, so that it stops by itself
//! when its parent dies, even by SIGKILL (the child's own SIGTERM handling then runs: see
//! [`crate::executor::shutdown`] for how an orphan treats the repeated signal the kernel
//! sends). A parent that died before the `prctl` would never send it, so the child checks
//! its parent is still the one that forked it and exits 1 otherwise. `teleop run`'s
//! children also get their own process group, so that the terminal's Ctrl-C reaches only
//! `teleop run`, which forwards it.
//!
//! ```no_run
//! let mut cmd = std::process::Command::new("sleep");
//! cmd.arg("1");
//! teleop::child_process::die_with_parent(&mut cmd, teleop::child_process::Group::Own);
//! cmd.status().expect("sleep runs");
//! ```

use std::os::unix::process::CommandExt;
use std::process::Command;

/// The process group of the child.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// The parent's (the terminal's signals reach the child too).
    Parent,
    /// A new one, led by the child (`setpgid(0, 0)`).
    Own,
}

/// Makes the child of `cmd` get SIGTERM when this process dies (`PR_SET_PDEATHSIG`), exit
/// 1 at once if this process is already gone, and run in `group`.
pub fn die_with_parent(cmd: &mut Command, group: Group) {
    let parent = std::process::id() as libc::pid_t;
    // SAFETY: between fork and exec only async-signal-safe calls: setpgid, prctl,
    // getppid, _exit.
    unsafe {
        cmd.pre_exec(move || {
            if group == Group::Own {
                libc::setpgid(0, 0);
            }
            libc::prctl(
                libc::PR_SET_PDEATHSIG,
                libc::SIGTERM as libc::c_ulong,
                0,
                0,
                0,
            );
            // The parent may have died before prctl: then nobody would stop us.
            if libc::getppid() != parent {
                libc::_exit(1);
            }
            Ok(())
        });
    }
}
