//! The wire types: what crosses shared memory between the master, controller and plant.
//!
//! Each type is `#[repr(C)]`, made of `u64`/`i64`/`[f64; N]` only (no padding, no
//! pointers), and carries a per-stream sequence number `seq` and the CLOCK_MONOTONIC send
//! time `t_send_ns` that the delay emulation keys on. The iceoryx2 type name includes the
//! joint count (`teleop.MasterCommand.v2.N2`), so a process built for another `N` (or an
//! older layout) fails to open the service with an explicit type mismatch instead of
//! reading garbage.
//!
//! ```
//! use shm_bridge::{MasterCommand, Message};
//! use rt_core::{MasterSample, Vector};
//! let sample = MasterSample::at_rest(Vector::<2>::new(0.1, 0.2));
//! let cmd = MasterCommand::from_sample(&sample);
//! assert_eq!(cmd.sample(), sample);
//! assert_eq!(MasterCommand::<2>::wire_type_name(), "teleop.MasterCommand.v2.N2");
//! ```
//!
//! Why not `#[derive(ZeroCopySend)] #[type_name("...")]`: the derive accepts a string
//! literal only, so on a type generic in `N` it would give every `N` the same name. The
//! impls here are the derive's expansion with the name built per `N` at compile time; the
//! field check the derive does is kept (see `assert_fields_are_zero_copy`).
use core::fmt::Debug;

use iceoryx2::prelude::ZeroCopySend;
use rt_core::{JointState, MasterSample, Vector};

/// A sample that travels over the bridge: a stream name, a sequence number and a send time.
///
/// Implemented by the four wire types; the publisher/subscriber wrappers are generic over it.
pub trait Message: Copy + Debug + ZeroCopySend + 'static {
    /// The service name under the instance prefix, e.g. `master_cmd` in `<instance>/master_cmd`.
    const STREAM: &'static str;
    /// Per-stream sequence number, starting at 0 and incremented by one per sample sent.
    fn seq(&self) -> u64;
    /// CLOCK_MONOTONIC time the sample was sent, ns.
    fn t_send_ns(&self) -> i64;
    /// Sets `seq` and `t_send_ns` (done by [`Publisher::send`](crate::Publisher::send)).
    fn set_stamp(&mut self, seq: u64, t_send_ns: i64);
    /// The publisher's count of samples it sent on this stream before this one: 0, 1, 2,
    /// ... without gaps, whatever `seq` does (a sender that skips a tick leaves a gap in
    /// `seq`, not here). A gap here is a sample lost in transport.
    fn sent_index(&self) -> u64;
    /// Sets [`Message::sent_index`] (done by the [`Publisher`](crate::Publisher) on every
    /// send).
    fn set_sent_index(&mut self, index: u64);
    /// The iceoryx2 type name, including the joint count.
    fn wire_type_name() -> &'static str {
        // SAFETY: `type_name` only reads a constant; the layout guarantee it asks for is
        // given by the `#[repr(C)]` definitions in this file.
        unsafe { <Self as ZeroCopySend>::type_name() }
    }
}

/// A fixed-size, `const`-built ASCII name: `<base>.N<joints>`.
struct NameBuf {
    bytes: [u8; 64],
    len: usize,
}

impl NameBuf {
    const fn new(base: &str, joints: usize) -> Self {
        let base = base.as_bytes();
        let mut bytes = [0u8; 64];
        let mut len = 0;
        while len < base.len() {
            bytes[len] = base[len];
            len += 1;
        }
        bytes[len] = b'.';
        bytes[len + 1] = b'N';
        len += 2;
        let mut digits = [0u8; 20];
        let mut count = 0;
        let mut rest = joints;
        loop {
            digits[count] = b'0' + (rest % 10) as u8;
            count += 1;
            rest /= 10;
            if rest == 0 {
                break;
            }
        }
        while count > 0 {
            count -= 1;
            bytes[len] = digits[count];
            len += 1;
        }
        Self { bytes, len }
    }

    const fn as_str(&'static self) -> &'static str {
        match core::str::from_utf8(self.bytes.split_at(self.len).0) {
            Ok(s) => s,
            Err(_) => panic!("wire type names are ASCII"),
        }
    }
}

/// Compile-time check the derive would do: every field is itself `ZeroCopySend`.
const fn assert_fields_are_zero_copy<const N: usize>() {
    const fn is_zero_copy<T: ZeroCopySend>() {}
    is_zero_copy::<u64>();
    is_zero_copy::<i64>();
    is_zero_copy::<[f64; N]>();
}

macro_rules! wire_type {
    ($ty:ident, $stream:literal, $name:literal) => {
        impl<const N: usize> $ty<N> {
            const NAME_BUF: NameBuf = NameBuf::new($name, N);
            const NAME_REF: &'static NameBuf = &Self::NAME_BUF;
            const TYPE_NAME: &'static str = {
                assert_fields_are_zero_copy::<N>();
                Self::NAME_REF.as_str()
            };
        }

        // SAFETY: `#[repr(C)]`, only `u64`, `i64` and `[f64; N]` fields: self-contained, no
        // pointers, the same layout in every process built from this crate. The type name
        // carries the layout version and `N`.
        unsafe impl<const N: usize> ZeroCopySend for $ty<N> {
            unsafe fn type_name() -> &'static str {
                Self::TYPE_NAME
            }
        }

        impl<const N: usize> Message for $ty<N> {
            const STREAM: &'static str = $stream;
            fn seq(&self) -> u64 {
                self.seq
            }
            fn t_send_ns(&self) -> i64 {
                self.t_send_ns
            }
            fn set_stamp(&mut self, seq: u64, t_send_ns: i64) {
                self.seq = seq;
                self.t_send_ns = t_send_ns;
            }
            fn sent_index(&self) -> u64 {
                self.sent_index
            }
            fn set_sent_index(&mut self, index: u64) {
                self.sent_index = index;
            }
        }
    };
}

/// Master to controller: the master's `q_m`, `q'_m`, `q''_m` (rad, rad/s, rad/s²), eq. 7.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MasterCommand<const N: usize> {
    /// Sequence number on the `master_cmd` stream.
    pub seq: u64,
    /// CLOCK_MONOTONIC send time, ns.
    pub t_send_ns: i64,
    /// The publisher's running count of samples sent ([`Message::sent_index`]).
    pub sent_index: u64,
    /// Master joint positions, rad.
    pub q: [f64; N],
    /// Master joint velocities, rad/s.
    pub qd: [f64; N],
    /// Master joint accelerations, rad/s².
    pub qdd: [f64; N],
}
wire_type!(MasterCommand, "master_cmd", "teleop.MasterCommand.v2");

impl<const N: usize> MasterCommand<N> {
    /// A command carrying `sample`, with `seq = 0`, `t_send_ns = 0` (stamped on send).
    pub fn from_sample(sample: &MasterSample<N>) -> Self {
        Self {
            seq: 0,
            t_send_ns: 0,
            sent_index: 0,
            q: sample.q.into(),
            qd: sample.qd.into(),
            qdd: sample.qdd.into(),
        }
    }

    /// The master sample it carries.
    pub fn sample(&self) -> MasterSample<N> {
        MasterSample {
            q: Vector::from(self.q),
            qd: Vector::from(self.qd),
            qdd: Vector::from(self.qdd),
        }
    }
}

/// Plant to controller: the slave's `q_s`, `q'_s` and the measured interaction force.
///
/// ```
/// use shm_bridge::SlaveState;
/// use rt_core::{JointState, Vector};
/// let s = SlaveState::from_state(&JointState::at_rest(Vector::<2>::new(1.0, 2.0)), &Vector::<2>::zeros());
/// assert_eq!(s.state().q, Vector::<2>::new(1.0, 2.0));
/// ```
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlaveState<const N: usize> {
    /// Sequence number on the `slave_state` stream.
    pub seq: u64,
    /// CLOCK_MONOTONIC send time, ns.
    pub t_send_ns: i64,
    /// The publisher's running count of samples sent ([`Message::sent_index`]).
    pub sent_index: u64,
    /// Slave joint positions, rad.
    pub q: [f64; N],
    /// Slave joint velocities, rad/s.
    pub qd: [f64; N],
    /// Measured interaction force, mapped to the joints (`J^T F`), N·m.
    pub force: [f64; N],
    /// The plant's brake: [`BrakeStatus::NONE`] while released, otherwise engaged with a
    /// cause code ([`BrakeStatus`]); latched, so every later state carries it too.
    pub brake: u64,
    /// The plant tick at which the brake engaged (0 while released).
    pub brake_tick: u64,
}
wire_type!(SlaveState, "slave_state", "teleop.SlaveState.v2");

impl<const N: usize> SlaveState<N> {
    /// A state message with `seq = 0`, `t_send_ns = 0` (stamped on send).
    pub fn from_state(state: &JointState<N>, force: &Vector<N>) -> Self {
        Self {
            seq: 0,
            t_send_ns: 0,
            sent_index: 0,
            q: state.q.into(),
            qd: state.qd.into(),
            force: (*force).into(),
            brake: BrakeStatus::NONE.0,
            brake_tick: 0,
        }
    }

    /// The plant's brake as this state reports it, with the tick it engaged at.
    ///
    /// ```
    /// use shm_bridge::{BrakeStatus, SlaveState};
    /// use rt_core::{JointState, Vector};
    /// let mut s = SlaveState::<2>::from_state(&JointState::at_rest(Vector::zeros()), &Vector::zeros());
    /// assert_eq!(s.brake_status(), None);
    /// s.set_brake(BrakeStatus::STALE_COMMAND, 5086);
    /// assert_eq!(s.brake_status(), Some((BrakeStatus::STALE_COMMAND, 5086)));
    /// ```
    pub fn brake_status(&self) -> Option<(BrakeStatus, u64)> {
        (self.brake != BrakeStatus::NONE.0).then_some((BrakeStatus(self.brake), self.brake_tick))
    }

    /// Marks the plant's brake engaged since plant tick `tick`, for `cause`.
    pub fn set_brake(&mut self, cause: BrakeStatus, tick: u64) {
        self.brake = cause.0;
        self.brake_tick = tick;
    }

    /// The joint state it carries.
    pub fn state(&self) -> JointState<N> {
        JointState {
            q: Vector::from(self.q),
            qd: Vector::from(self.qd),
        }
    }

    /// The measured interaction force, N·m.
    pub fn force(&self) -> Vector<N> {
        Vector::from(self.force)
    }
}

/// The plant's brake state on the wire ([`SlaveState::brake`]): released, or engaged for
/// one of the causes the plant knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BrakeStatus(pub u64);

impl BrakeStatus {
    /// Released.
    pub const NONE: Self = Self(0);
    /// Engaged by the plant's watchdog: no fresh torque command for
    /// `[safety] brake_after` (the controller is dead or stalled).
    pub const STALE_COMMAND: Self = Self(1);
    /// Engaged because the controller asked for it (it lost the plant state).
    pub const REQUESTED: Self = Self(2);
    /// Engaged because the plant is stopping (SIGTERM, a peer's failure).
    pub const SHUTDOWN: Self = Self(3);

    /// `stale_command`, `requested`, `shutdown`, `none`, or `unknown`.
    pub fn name(self) -> &'static str {
        match self {
            Self::NONE => "none",
            Self::STALE_COMMAND => "stale_command",
            Self::REQUESTED => "requested",
            Self::SHUTDOWN => "shutdown",
            _ => "unknown",
        }
    }
}

/// Controller to plant: the torque to hold until the next one, and which plant state it
/// answers, so the plant can measure the end-to-end latency
/// `t_arrival - answers_t_send_ns`.
///
/// ```
/// use shm_bridge::{Message, SlaveState, TorqueCommand};
/// use rt_core::Vector;
/// let mut state = SlaveState::<2>::from_state(&rt_core::JointState::at_rest(Vector::zeros()), &Vector::zeros());
/// state.set_stamp(7, 1_000);
/// let cmd = TorqueCommand::answering(&state, &Vector::<2>::new(0.5, -0.5));
/// assert_eq!((cmd.answers_seq, cmd.answers_t_send_ns), (7, 1_000));
/// ```
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueCommand<const N: usize> {
    /// Sequence number on the `torque_cmd` stream.
    pub seq: u64,
    /// CLOCK_MONOTONIC send time, ns.
    pub t_send_ns: i64,
    /// The publisher's running count of samples sent ([`Message::sent_index`]).
    pub sent_index: u64,
    /// `seq` of the [`SlaveState`] this torque was computed from.
    pub answers_seq: u64,
    /// `t_send_ns` of that [`SlaveState`], ns.
    pub answers_t_send_ns: i64,
    /// Joint torques as applied by the controller (after its limit), N·m.
    pub tau: [f64; N],
    /// Bit 0: brake request ([`TorqueCommand::BRAKE_REQUEST`]): the controller asks the
    /// plant to engage its brake (it has lost the plant state); `tau` is then zero.
    pub flags: u64,
}
wire_type!(TorqueCommand, "torque_cmd", "teleop.TorqueCommand.v3");

impl<const N: usize> TorqueCommand<N> {
    /// A torque command answering `state`, with `seq = 0`, `t_send_ns = 0` (stamped on send).
    pub fn answering(state: &SlaveState<N>, tau: &Vector<N>) -> Self {
        Self {
            seq: 0,
            t_send_ns: 0,
            sent_index: 0,
            answers_seq: state.seq,
            answers_t_send_ns: state.t_send_ns,
            tau: (*tau).into(),
            flags: 0,
        }
    }

    /// The `flags` bit of a brake request.
    pub const BRAKE_REQUEST: u64 = 1;

    /// A brake request answering `state`: `tau = 0` and [`TorqueCommand::BRAKE_REQUEST`].
    ///
    /// ```
    /// use shm_bridge::{SlaveState, TorqueCommand};
    /// use rt_core::Vector;
    /// let state = SlaveState::<2>::from_state(&rt_core::JointState::at_rest(Vector::zeros()), &Vector::zeros());
    /// let cmd = TorqueCommand::brake_request(&state);
    /// assert!(cmd.requests_brake());
    /// assert_eq!(cmd.tau(), Vector::<2>::zeros());
    /// assert!(!TorqueCommand::answering(&state, &Vector::zeros()).requests_brake());
    /// ```
    pub fn brake_request(state: &SlaveState<N>) -> Self {
        Self {
            flags: Self::BRAKE_REQUEST,
            ..Self::answering(state, &Vector::zeros())
        }
    }

    /// Whether this command asks the plant to brake.
    pub fn requests_brake(&self) -> bool {
        self.flags & Self::BRAKE_REQUEST != 0
    }

    /// The torque, N·m.
    pub fn tau(&self) -> Vector<N> {
        Vector::from(self.tau)
    }
}

/// Slave side to master: the measured interaction force fed back to the operator, delayed
/// by `T_s(t)` on the master's side.
///
/// ```
/// use shm_bridge::ForceFeedback;
/// use rt_core::Vector;
/// let f = ForceFeedback::from_force(&Vector::<2>::new(0.3, 0.0));
/// assert_eq!(f.force(), Vector::<2>::new(0.3, 0.0));
/// ```
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceFeedback<const N: usize> {
    /// Sequence number on the `force_feedback` stream.
    pub seq: u64,
    /// CLOCK_MONOTONIC send time, ns.
    pub t_send_ns: i64,
    /// The publisher's running count of samples sent ([`Message::sent_index`]).
    pub sent_index: u64,
    /// Interaction force in the master's joint space, N·m.
    pub force: [f64; N],
}
wire_type!(ForceFeedback, "force_feedback", "teleop.ForceFeedback.v2");

impl<const N: usize> ForceFeedback<N> {
    /// A feedback message with `seq = 0`, `t_send_ns = 0` (stamped on send).
    pub fn from_force(force: &Vector<N>) -> Self {
        Self {
            seq: 0,
            t_send_ns: 0,
            sent_index: 0,
            force: (*force).into(),
        }
    }

    /// The force, N·m.
    pub fn force(&self) -> Vector<N> {
        Vector::from(self.force)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_carry_the_joint_count() {
        assert_eq!(SlaveState::<6>::wire_type_name(), "teleop.SlaveState.v2.N6");
        assert_eq!(
            TorqueCommand::<12>::wire_type_name(),
            "teleop.TorqueCommand.v3.N12"
        );
        assert_eq!(
            ForceFeedback::<2>::wire_type_name(),
            "teleop.ForceFeedback.v2.N2"
        );
    }

    #[test]
    fn layouts_have_no_padding() {
        assert_eq!(core::mem::size_of::<MasterCommand<2>>(), 24 + 3 * 16);
        assert_eq!(core::mem::size_of::<SlaveState<2>>(), 24 + 3 * 16 + 16);
        assert_eq!(core::mem::size_of::<TorqueCommand<2>>(), 40 + 16 + 8);
        assert_eq!(core::mem::size_of::<ForceFeedback<2>>(), 24 + 16);
    }
}
