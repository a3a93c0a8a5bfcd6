//! The plant's drive: which torque command acts on each tick, and what the drive does
//! when its commands go stale, before and when its brake ([`crate::brake`]) engages.
//!
//! **Which command.** A drive applies at tick `s`'s time the newest command it has that
//! was stamped no later than that tick: the newest accepted command whose `seq` (the
//! controller tick that computed it) is at most `s`. A plant process that stalled and
//! then catches up on the ticks it missed must apply, to each of them, the command a
//! drive would have had at that tick's time, not the newest one at the moment it catches
//! up. [`CommandHistory`] keeps the commands received and not yet due, in a fixed-size
//! ring, and hands out the one due at each tick.
//!
//! **A stale command** ([`StaleDamping`]). The brake engages when the command due at
//! tick `s` is `brake_after_periods` or more old (`s - seq`): the watchdog counts each
//! tick, caught-up ones too. Before that the drive holds the command alone for
//! `after_periods` periods (it carries the gravity compensation), then holds it with an
//! added joint damping `-B_d q'`, a drive's velocity-damping fault reaction, until the
//! brake takes over (docs/safety.md, section 3, argues the numbers).
//!
//! [`Drive`] is the three together, as the plant process steps them once per integrated
//! tick; `teleop sim --timing-of` applies [`StaleDamping::torque`] to the commands the
//! run's `plant.csv` names, so both compute the same torque bit for bit. Everything is
//! allocation-free.
//!
//! ```
//! use plant_sim::brake::BrakeConfig;
//! use plant_sim::drive::{Drive, DriveCommand, StaleDamping};
//! use rt_core::Vector;
//! let b = Vector::<2>::new(50.0, 10.0);
//! let mut drive = Drive::<2, 8>::new(
//!     BrakeConfig::viscous(5, b),
//!     StaleDamping::new(2, b).expect("valid"),
//! )
//! .expect("valid");
//! let cmd = |seq, tau| DriveCommand { seq, answers_seq: 0, tau: Vector::<2>::repeat(tau), brake_request: false };
//! // The plant stalled after tick 0 and finds the commands of ticks 0..=3 at once.
//! for seq in 0..4 {
//!     drive.receive(cmd(seq, seq as f64));
//! }
//! let qd = Vector::<2>::zeros();
//! for s in 0..4 {
//!     let t = drive.tick(s, &qd);
//!     assert_eq!(t.applied.map(|c| c.seq), Some(s)); // each tick its own command
//!     assert_eq!(t.tau, Vector::<2>::repeat(s as f64));
//! }
//! // No command since: held, then damped (from 2 periods old), then braked (5).
//! assert!(!drive.tick(4, &qd).damped);
//! assert!(drive.tick(5, &qd).damped);
//! assert!(!drive.tick(7, &qd).braked);
//! assert!(drive.tick(8, &qd).braked);
//! ```

use heapless::Deque;
use rt_core::Vector;
use rt_core::safety::SafetyConfigError;

use crate::brake::{Brake, BrakeConfig, BrakeEvent, CommandArrival};

/// The drive's reaction to a stale torque command before its brake engages: the command
/// alone while it is less than `after_periods` old, then with an added joint damping
/// `-B_d q'`. `age_periods` is how many periods the command is older than the tick it
/// acts on (0: it was computed for this tick). With `after_periods >=
/// brake_after_periods` the damping never acts; a zero damping is the bare zero-order
/// hold.
///
/// ```
/// use plant_sim::drive::StaleDamping;
/// use rt_core::Vector;
/// let d = StaleDamping::<2>::new(10, Vector::<2>::new(50.0, 10.0)).expect("valid");
/// let (tau, qd) = (Vector::<2>::new(100.0, 20.0), Vector::<2>::new(0.5, -0.5));
/// assert_eq!(d.torque(&tau, 9, &qd), tau); // held alone
/// assert_eq!(d.torque(&tau, 10, &qd), Vector::<2>::new(75.0, 25.0)); // and damped
/// assert!(d.damps(10) && !d.damps(9));
/// assert!(StaleDamping::<2>::new(0, Vector::<2>::zeros()).is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaleDamping<const N: usize> {
    after_periods: u32,
    damping_nm_s_per_rad: Vector<N>,
}

impl<const N: usize> StaleDamping<N> {
    /// Damping `B_d` (finite, >= 0 per joint) from a command `after_periods` (>= 1) old.
    pub fn new(
        after_periods: u32,
        damping_nm_s_per_rad: Vector<N>,
    ) -> Result<Self, SafetyConfigError> {
        SafetyConfigError::require_periods("drive_damping_after_periods", after_periods)?;
        for i in 0..N {
            let b = damping_nm_s_per_rad[i];
            if !(b.is_finite() && b >= 0.0) {
                return Err(SafetyConfigError::joint(
                    "drive_damping_nm_s_per_rad",
                    i,
                    b,
                    "finite and >= 0 N m s/rad",
                ));
            }
        }
        Ok(Self {
            after_periods,
            damping_nm_s_per_rad,
        })
    }

    /// Whether a command `age_periods` old is damped.
    pub fn damps(&self, age_periods: u64) -> bool {
        age_periods >= u64::from(self.after_periods)
    }

    /// The drive's torque for `commanded`, `age_periods` old, at the joint speed `qd`
    /// (the tick's start): `commanded` while fresh enough, `commanded_i - B_d,i q'_i`
    /// after.
    pub fn torque(&self, commanded: &Vector<N>, age_periods: u64, qd: &Vector<N>) -> Vector<N> {
        if !self.damps(age_periods) {
            return *commanded;
        }
        Vector::from_fn(|i, _| commanded[i] - self.damping_nm_s_per_rad[i] * qd[i])
    }
}

/// One accepted torque command, as the drive keeps it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveCommand<const N: usize> {
    /// The controller tick that computed it (the command's `seq`).
    pub seq: u64,
    /// The plant state it answers.
    pub answers_seq: u64,
    /// Joint torques, N m (zero for a brake request).
    pub tau: Vector<N>,
    /// The controller asks for the brake.
    pub brake_request: bool,
}

/// The commands received and not yet due, oldest first, and the one in force: a
/// fixed-capacity ring of `CAP` commands, allocated with it. Commands must arrive in
/// increasing `seq` (the plant's torque guard rejects any other).
#[derive(Clone, Debug)]
pub struct CommandHistory<const N: usize, const CAP: usize> {
    pending: Deque<DriveCommand<N>, CAP>,
    applied: Option<DriveCommand<N>>,
    dropped: u64,
}

impl<const N: usize, const CAP: usize> Default for CommandHistory<N, CAP> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize, const CAP: usize> CommandHistory<N, CAP> {
    /// Empty: no command yet.
    pub const fn new() -> Self {
        Self {
            pending: Deque::new(),
            applied: None,
            dropped: 0,
        }
    }

    /// Keeps `command` until its tick. A full ring drops its oldest pending command
    /// (counted in [`dropped`](Self::dropped)): the ticks it was due on get the command
    /// before it, older, as a drive that never received it would.
    pub fn push(&mut self, command: DriveCommand<N>) {
        if self.pending.is_full() {
            self.pending.pop_front();
            self.dropped += 1;
        }
        let _ = self.pending.push_back(command);
    }

    /// The command due at tick `s` (the newest with `seq <= s`; `None` before the first),
    /// and what became due since the previous call: [`CommandArrival::BrakeRequest`] if
    /// any of them asked for the brake, else [`CommandArrival::Torque`] if there were
    /// any, else [`CommandArrival::Nothing`]. Ticks must be asked in increasing order.
    pub fn at(&mut self, s: u64) -> (Option<DriveCommand<N>>, CommandArrival) {
        let mut arrival = CommandArrival::Nothing;
        while let Some(c) = self.pending.pop_front_if(|c| c.seq <= s) {
            arrival = if c.brake_request || arrival == CommandArrival::BrakeRequest {
                CommandArrival::BrakeRequest
            } else {
                CommandArrival::Torque
            };
            self.applied = Some(c);
        }
        (self.applied, arrival)
    }

    /// Commands received and not yet due.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    /// Commands dropped from a full ring.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

/// What the drive did on one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveTick<const N: usize> {
    /// The joint torque over the tick: the command (damped when stale), or the brake's.
    pub tau: Vector<N>,
    /// The command in force (`None` before the first).
    pub applied: Option<DriveCommand<N>>,
    /// How many periods old it is (`s - seq`; 0 without one).
    pub age_periods: u64,
    /// The stale command's damping acted (brake released, command old enough).
    pub damped: bool,
    /// The brake acted (power-on hold included).
    pub braked: bool,
    /// The brake's state change at this tick, if any.
    pub event: Option<BrakeEvent>,
}

/// The plant's drive: its command history, its stale-command reaction and its brake.
#[derive(Clone, Debug)]
pub struct Drive<const N: usize, const CAP: usize> {
    history: CommandHistory<N, CAP>,
    brake: Brake<N>,
    damping: StaleDamping<N>,
}

impl<const N: usize, const CAP: usize> Drive<N, CAP> {
    /// A drive with its brake engaged for power-on (released by the first command).
    pub fn new(brake: BrakeConfig<N>, damping: StaleDamping<N>) -> Result<Self, SafetyConfigError> {
        Ok(Self {
            history: CommandHistory::new(),
            brake: Brake::new(brake)?,
            damping,
        })
    }

    /// An accepted command, kept until its tick.
    pub fn receive(&mut self, command: DriveCommand<N>) {
        self.history.push(command);
    }

    /// Tick `s` (in increasing order, every tick), at the joint speed `qd` of its start:
    /// the command due, the brake's watchdog on its age (a tick without a command at
    /// most `brake_after_periods - 1` old engages it), and the torque.
    pub fn tick(&mut self, s: u64, qd: &Vector<N>) -> DriveTick<N> {
        let (applied, arrival) = self.history.at(s);
        let event = match (arrival, applied) {
            (CommandArrival::BrakeRequest, _) => self.brake.on_tick(s, arrival),
            // The brake's watchdog counts from the command's own tick.
            (CommandArrival::Torque, Some(c)) => {
                let fresh = self.brake.on_tick(c.seq, arrival);
                let now = (c.seq < s)
                    .then(|| self.brake.on_tick(s, CommandArrival::Nothing))
                    .flatten();
                now.or(fresh)
            }
            _ => self.brake.on_tick(s, CommandArrival::Nothing),
        };
        let commanded = applied.map_or(Vector::zeros(), |c| c.tau);
        let age_periods = applied.map_or(0, |c| s.saturating_sub(c.seq));
        let braked = self.brake.is_engaged();
        let damped = !braked && self.damping.damps(age_periods);
        let tau = if braked {
            self.brake.joint_torque(&commanded, qd)
        } else {
            self.damping.torque(&commanded, age_periods, qd)
        };
        DriveTick {
            tau,
            applied,
            age_periods,
            damped,
            braked,
            event,
        }
    }

    /// The brake.
    pub fn brake(&self) -> &Brake<N> {
        &self.brake
    }

    /// The command history.
    pub fn history(&self) -> &CommandHistory<N, CAP> {
        &self.history
    }
}
