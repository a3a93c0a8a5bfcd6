//! The safety layer's events in one enum, and a fixed-capacity log the real-time thread
//! pushes them into for the shell to drain.
//!
//! The log keeps the **oldest** events when it is full and counts the ones it had to drop:
//! after a fault the first event is usually the cause, the later ones its consequences.
//!
//! ```
//! use rt_core::safety::{EventLog, SafetyEvent, StopCause};
//! let mut log = EventLog::<2>::new();
//! for t_ns in 0..3 {
//!     log.push(SafetyEvent::SafeStopEngaged { t_ns, cause: StopCause::DeadlineOverruns });
//! }
//! assert_eq!(log.dropped(), 1);
//! assert_eq!(log.pop(), Some(SafetyEvent::SafeStopEngaged { t_ns: 0, cause: StopCause::DeadlineOverruns }));
//! ```

use heapless::Deque;

use crate::safety::{MasterTransition, PlantTransition};

/// Why the controller switched to the safe stop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StopCause {
    /// The master watchdog reached [`MasterMode::SafeStop`](crate::safety::MasterMode::SafeStop).
    MasterLost,
    /// The executor's deadline-miss escalation fired.
    DeadlineOverruns,
    /// Asked for by the operator or the shell.
    Requested,
    /// A joint's measured following error stayed beyond its window for longer than the
    /// time-out ([`FollowingErrorMonitor`](crate::safety::FollowingErrorMonitor)).
    FollowingError,
}

/// Something the safety layer did, with the tick time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SafetyEvent {
    /// The master watchdog changed mode.
    Master(MasterTransition),
    /// The plant-state watchdog started or stopped commanding.
    PlantState(PlantTransition),
    /// The safe-stop controller took over.
    SafeStopEngaged {
        /// `now_ns` of the tick.
        t_ns: i64,
        /// Why.
        cause: StopCause,
    },
    /// The plant reported its brake engaged: the controller stopped commanding.
    PlantBraked {
        /// The tick time at which the controller saw it, ns.
        t_ns: i64,
        /// The plant's tick at which the brake engaged.
        plant_tick: u64,
    },
}

/// A first-in first-out log of at most `CAP` events that never allocates.
#[derive(Clone, Debug)]
pub struct EventLog<const CAP: usize> {
    events: Deque<SafetyEvent, CAP>,
    dropped: u64,
}

impl<const CAP: usize> EventLog<CAP> {
    /// An empty log.
    pub const fn new() -> Self {
        Self {
            events: Deque::new(),
            dropped: 0,
        }
    }

    /// Appends `event`; when full, drops it and counts it. Returns whether it was kept.
    pub fn push(&mut self, event: SafetyEvent) -> bool {
        match self.events.push_back(event) {
            Ok(()) => true,
            Err(_) => {
                self.dropped = self.dropped.saturating_add(1);
                false
            }
        }
    }

    /// Removes and returns the oldest event.
    pub fn pop(&mut self) -> Option<SafetyEvent> {
        self.events.pop_front()
    }

    /// Events waiting.
    pub fn len(&self) -> usize {
        self.events.len()
    }

    /// Whether no event is waiting.
    pub fn is_empty(&self) -> bool {
        self.events.is_empty()
    }

    /// Events dropped because the log was full.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// The waiting events, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &SafetyEvent> {
        self.events.iter()
    }
}

impl<const CAP: usize> Default for EventLog<CAP> {
    fn default() -> Self {
        Self::new()
    }
}
