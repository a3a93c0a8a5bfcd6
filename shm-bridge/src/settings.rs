//! The service settings, in one place: every process of a run opens every service with
//! exactly these values, so `open_or_create` never fails on a mismatch between processes.
//!
//! iceoryx2 treats the values given on *open* as minimum requirements that the existing
//! service must meet (and `enable_safe_overflow` as a must-match), so two binaries built
//! with different settings fail to connect with `DoesNotSupportRequested...` or
//! `IncompatibleOverflowBehavior`; [`BridgeError`](crate::BridgeError) says so.
//!
//! ```
//! use shm_bridge::SERVICE_SETTINGS;
//! assert_eq!(SERVICE_SETTINGS.max_publishers, 1);
//! assert!(SERVICE_SETTINGS.enable_safe_overflow);
//! ```

use core::fmt::Debug;

use iceoryx2::prelude::ZeroCopySend;
use iceoryx2::service::Service;
use iceoryx2::service::builder::publish_subscribe::Builder;

/// The publish-subscribe settings of one stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ServiceSettings {
    /// Samples a subscriber's queue holds before the oldest is overwritten. 2048 is 2 s at
    /// 1 kHz and 512 ms at 4 kHz: twice the longest silence the `non-rt` safety profile
    /// tolerates before a peer is dead (250 ms), so a consumer that the profile still
    /// counts as alive never loses a sample to a full queue (measured: 256 lost 274
    /// samples to a 100 ms plant stall in a 10-minute soak at 4 kHz). A consumer that
    /// stalls longer loses the oldest samples, which shows up as a gap in their
    /// `sent_index` (lost in transport), never as backpressure.
    pub subscriber_max_buffer_size: usize,
    /// Samples a late-joining subscriber receives from before it connected. 0: a
    /// subscriber starts with what is sent after it connected (the delay emulation keys on
    /// send time, so replayed history would only be old, already-late samples).
    pub history_size: usize,
    /// Exactly one writer per stream.
    pub max_publishers: usize,
    /// The consumer plus room for monitors and tests.
    pub max_subscribers: usize,
    /// Processes (nodes) that may open one service.
    pub max_nodes: usize,
    /// `true`: a full subscriber queue overwrites its oldest sample (newest wins, the
    /// publisher never blocks). The RT loop must never wait on a slow peer.
    pub enable_safe_overflow: bool,
    /// Samples a subscriber may hold at once. The wrappers copy the payload out and release
    /// the sample immediately, so 2 is plenty.
    pub subscriber_max_borrowed_samples: usize,
    /// Samples a publisher may have loaned at once; the wrappers loan one and send it.
    pub publisher_max_loaned_samples: usize,
}

/// The settings every process uses for every stream.
pub const SERVICE_SETTINGS: ServiceSettings = ServiceSettings {
    subscriber_max_buffer_size: 2048,
    history_size: 0,
    max_publishers: 1,
    max_subscribers: 4,
    max_nodes: 8,
    enable_safe_overflow: true,
    subscriber_max_borrowed_samples: 2,
    publisher_max_loaned_samples: 2,
};

impl ServiceSettings {
    /// `builder` with the service's settings (all but the publisher's
    /// `publisher_max_loaned_samples`, a port setting), before `open_or_create`: how the
    /// [`Bridge`](crate::Bridge) opens every stream, for code that opens a service of its
    /// own with the same settings (the bare-iceoryx2 side of `benches/bridge_rtt.rs`).
    pub fn apply<M, H, S>(&self, builder: Builder<M, H, S>) -> Builder<M, H, S>
    where
        M: Debug + ?Sized + ZeroCopySend,
        H: Debug + ZeroCopySend,
        S: Service,
    {
        builder
            .subscriber_max_buffer_size(self.subscriber_max_buffer_size)
            .history_size(self.history_size)
            .max_publishers(self.max_publishers)
            .max_subscribers(self.max_subscribers)
            .max_nodes(self.max_nodes)
            .enable_safe_overflow(self.enable_safe_overflow)
            .subscriber_max_borrowed_samples(self.subscriber_max_borrowed_samples)
    }
}
