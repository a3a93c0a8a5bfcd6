//! The typed ports: one [`Bridge`] (an iceoryx2 node) per process, and a [`Publisher`] /
//! [`Subscriber`] per stream, all opened with [`SERVICE_SETTINGS`].
//!
//! ```
//! use shm_bridge::{Bridge, Instance, MasterCommand, Message};
//! use rt_core::{MasterSample, Vector};
//! let run = Instance::new("doc-port").expect("valid name");
//! let bridge = Bridge::open(&run, "doc").expect("iceoryx2 node");
//! let mut tx = bridge.publisher::<MasterCommand<2>>().expect("service");
//! let rx = bridge.subscriber::<MasterCommand<2>>().expect("service");
//! let sent = tx.send(MasterCommand::from_sample(&MasterSample::at_rest(Vector::zeros()))).expect("send");
//! let got = rx.receive().expect("receive").expect("one sample");
//! assert_eq!((got.seq(), got.t_send_ns()), (sent.seq(), sent.t_send_ns()));
//! drop((tx, rx, bridge));
//! run.remove().expect("cleanup");
//! assert!(run.leftover_files().is_empty());
//! ```
//!
//! The hot path ([`Publisher::send`], [`Subscriber::receive`]) allocates nothing with the
//! pinned iceoryx2 release (checked by `tests/hot_path_alloc.rs`), takes no lock shared
//! with another process, and makes no syscall but the clock read (vDSO).
use core::cell::Cell;

use iceoryx2::port::publisher::Publisher as IoxPublisher;
use iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as IoxPortFactory;

use crate::{BridgeError, CleanupReport, Instance, Message, SERVICE_SETTINGS, monotonic_ns};

/// One process's connection to an instance: an iceoryx2 node named after the process role.
/// Not `Send`: create it on the thread that uses its ports.
pub struct Bridge {
    instance: Instance,
    node_name: String,
    node: Node<ipc::Service>,
    startup_cleanup: CleanupReport,
}

impl Bridge {
    /// Creates the node `node_name` (e.g. `"controller"`) in `instance`, after running
    /// iceoryx2's dead-node cleanup on the instance (the result is in
    /// [`Bridge::startup_cleanup`]). For leftovers of *other*, crashed runs call
    /// [`cleanup_stale_runs`](crate::cleanup_stale_runs) first.
    pub fn open(instance: &Instance, node_name: &str) -> Result<Self, BridgeError> {
        let iox_name = NodeName::new(node_name).map_err(|e| BridgeError::InvalidNodeName {
            name: node_name.to_owned(),
            reason: format!("{e:?}"),
        })?;
        let startup_cleanup = instance.cleanup_dead_nodes();
        let node = NodeBuilder::new()
            .name(&iox_name)
            .config(instance.iceoryx2_config())
            // The processes handle SIGINT/SIGTERM themselves (stop the loop, drop the
            // ports); iceoryx2 must not install handlers behind their back.
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| BridgeError::NodeCreation {
                node: node_name.to_owned(),
                instance: instance.name().to_owned(),
                cause: format!("{e:?}"),
            })?;
        Ok(Self {
            instance: instance.clone(),
            node_name: node_name.to_owned(),
            node,
            startup_cleanup,
        })
    }

    /// What the dead-node cleanup at [`Bridge::open`] removed.
    pub fn startup_cleanup(&self) -> &CleanupReport {
        &self.startup_cleanup
    }

    /// The instance this node belongs to.
    pub fn instance(&self) -> &Instance {
        &self.instance
    }

    /// The node name.
    pub fn node_name(&self) -> &str {
        &self.node_name
    }

    /// The publisher of stream `M::STREAM`. Each stream has one publisher per instance.
    pub fn publisher<M: Message>(&self) -> Result<Publisher<M>, BridgeError> {
        let (service, factory) = self.service::<M>()?;
        let inner = factory
            .publisher_builder()
            .max_loaned_samples(SERVICE_SETTINGS.publisher_max_loaned_samples)
            .create()
            .map_err(port_error(
                &service,
                "publisher",
                "each stream has exactly one publisher per instance; is another process of \
                 this instance already publishing it?",
            ))?;
        Ok(Publisher {
            inner,
            factory,
            service,
            next_seq: 0,
            sent: Cell::new(0),
        })
    }

    /// A subscriber of stream `M::STREAM`.
    pub fn subscriber<M: Message>(&self) -> Result<Subscriber<M>, BridgeError> {
        let (service, factory) = self.service::<M>()?;
        let inner = factory
            .subscriber_builder()
            .buffer_size(SERVICE_SETTINGS.subscriber_max_buffer_size)
            .create()
            .map_err(port_error(
                &service,
                "subscriber",
                "at most SERVICE_SETTINGS.max_subscribers subscribers per stream",
            ))?;
        Ok(Subscriber {
            inner,
            factory,
            service,
            stats: Cell::new(StreamStats::default()),
        })
    }

    fn service<M: Message>(
        &self,
    ) -> Result<(String, IoxPortFactory<ipc::Service, M, ()>), BridgeError> {
        let service = self.instance.service_name(M::STREAM);
        let name = ServiceName::new(&service).map_err(|e| BridgeError::Service {
            service: service.clone(),
            cause: format!("{e:?}"),
            hint: "the instance name or stream is not a valid iceoryx2 service name",
        })?;
        let factory = SERVICE_SETTINGS
            .apply(self.node.service_builder(&name).publish_subscribe::<M>())
            .open_or_create()
            .map_err(|e| BridgeError::Service {
                service: service.clone(),
                cause: format!("{e:?}"),
                hint: open_hint(&e),
            })?;
        Ok((service, factory))
    }
}

/// The error of iceoryx2 failing to create the `port` (`"publisher"`, `"subscriber"`) of
/// `service`, with the `hint` for the operator.
fn port_error<E: core::fmt::Debug>(
    service: &str,
    port: &'static str,
    hint: &'static str,
) -> impl FnOnce(E) -> BridgeError {
    move |e| BridgeError::Port {
        service: service.to_owned(),
        port,
        cause: format!("{e:?}"),
        hint,
    }
}

fn open_hint(e: &PublishSubscribeOpenOrCreateError) -> &'static str {
    use PublishSubscribeOpenError as O;
    match e {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(open) => match open {
            O::IncompatibleTypes => {
                "another process of this instance uses a different wire type (joint count or \
                 layout version in the type name); build all processes from the same source"
            }
            O::IncompatibleOverflowBehavior
            | O::DoesNotSupportRequestedMinBufferSize
            | O::DoesNotSupportRequestedMinHistorySize
            | O::DoesNotSupportRequestedMinSubscriberBorrowedSamples
            | O::DoesNotSupportRequestedAmountOfPublishers
            | O::DoesNotSupportRequestedAmountOfSubscribers
            | O::DoesNotSupportRequestedAmountOfNodes => {
                "the service was created with other settings; all processes must be built \
                 with the same SERVICE_SETTINGS"
            }
            O::ExceedsMaxNumberOfNodes => {
                "too many processes opened this service (SERVICE_SETTINGS.max_nodes)"
            }
            O::InsufficientPermissions => {
                "the service files belong to another user; use another --instance"
            }
            O::ServiceInCorruptedState | O::IsMarkedForDestruction | O::HangsInCreation => {
                "a crashed earlier run left it behind; use another --instance or run the \
                 stale-run cleanup (shm_bridge::cleanup_stale_runs)"
            }
            _ => "see the iceoryx2 failure",
        },
        _ => {
            "a crashed earlier run may have left it half-created; use another --instance or \
              run the stale-run cleanup (shm_bridge::cleanup_stale_runs)"
        }
    }
}

/// What [`Publisher::send`] stamped on a sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sent {
    seq: u64,
    t_send_ns: i64,
}

impl Sent {
    /// The sequence number given to the sample.
    pub fn seq(&self) -> u64 {
        self.seq
    }
    /// Its CLOCK_MONOTONIC send time, ns.
    pub fn t_send_ns(&self) -> i64 {
        self.t_send_ns
    }
}

/// The writer of one stream. Stamps each sample with the next sequence number and the send
/// time, then loans a shared-memory chunk, writes and sends it (one copy of a few dozen
/// bytes into shared memory, no allocation). Every sample it sends carries its
/// [`Message::sent_index`], so receivers can count what the transport lost.
pub struct Publisher<M: Message> {
    inner: IoxPublisher<ipc::Service, M, ()>,
    factory: IoxPortFactory<ipc::Service, M, ()>,
    service: String,
    next_seq: u64,
    sent: Cell<u64>,
}

impl<M: Message> Publisher<M> {
    /// Sends `msg` with the next sequence number and `t_send_ns` = CLOCK_MONOTONIC now.
    pub fn send(&mut self, mut msg: M) -> Result<Sent, BridgeError> {
        let stamp = Sent {
            seq: self.next_seq,
            t_send_ns: monotonic_ns(),
        };
        msg.set_stamp(stamp.seq, stamp.t_send_ns);
        self.send_as_is(msg)?;
        self.next_seq += 1;
        Ok(stamp)
    }

    /// Sends `msg` with its `seq` and `t_send_ns` as given, without stamping (the
    /// processes number samples by tick; replay, simulated clocks, tests). Does not
    /// advance this publisher's sequence counter; sets [`Message::sent_index`].
    pub fn send_as_is(&self, mut msg: M) -> Result<(), BridgeError> {
        msg.set_sent_index(self.sent.get());
        self.relay(msg)
    }

    /// Sends `msg` exactly as given, its [`Message::sent_index`] included: for a relay
    /// (the zenoh gateway of `teleop`) that forwards another publisher's samples, so that
    /// the final receiver counts what was lost anywhere on the way. Counts in
    /// [`Publisher::sent`] like any send.
    pub fn relay(&self, msg: M) -> Result<(), BridgeError> {
        let sample = self
            .inner
            .loan_uninit()
            .map_err(|e| BridgeError::Transfer {
                service: self.service.clone(),
                operation: "loan",
                cause: format!("{e:?}"),
            })?;
        sample
            .write_payload(msg)
            .send()
            .map_err(|e| BridgeError::Transfer {
                service: self.service.clone(),
                operation: "send",
                cause: format!("{e:?}"),
            })?;
        self.sent.set(self.sent.get() + 1);
        Ok(())
    }

    /// Samples sent so far.
    pub fn sent(&self) -> u64 {
        self.sent.get()
    }

    /// Subscribers of the stream that exist now (in any process).
    pub fn peers(&self) -> usize {
        self.factory.dynamic_config().number_of_subscribers()
    }

    /// Builds the connections to the subscribers that exist now. iceoryx2 does this
    /// lazily on the first send after a subscriber appears (formatting a name and
    /// opening shared memory: allocations and system calls); call it before the real-time
    /// loop, once [`Publisher::peers`] shows every subscriber.
    pub fn connect(&self) -> Result<(), BridgeError> {
        update_connections(&self.inner, &self.service)
    }

    /// The sequence number the next [`Publisher::send`] will use.
    pub fn next_seq(&self) -> u64 {
        self.next_seq
    }

    /// The full service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

/// What a [`Subscriber`] counted of its stream, from the samples'
/// [`Message::sent_index`]: a gap there is a sample the transport lost (e.g. overwritten
/// in a full subscriber buffer), whatever the sender did with its `seq`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StreamStats {
    /// Samples received.
    pub received: u64,
    /// Samples the publisher sent between the first and the newest one received that
    /// never arrived.
    pub lost: u64,
    /// Samples that arrived with a `sent_index` not above the newest one seen (repeated
    /// or reordered; shared memory delivers neither, so a count here is a defect or a
    /// restarted publisher).
    pub reordered: u64,
    /// The newest `sent_index` received, if any.
    pub newest_index: Option<u64>,
}

impl StreamStats {
    /// Counts a sample with `index`.
    ///
    /// ```
    /// use shm_bridge::StreamStats;
    /// let mut s = StreamStats::default();
    /// for i in [0, 1, 4, 3, 5] {
    ///     s.count(i);
    /// }
    /// assert_eq!((s.received, s.lost, s.reordered, s.newest_index), (5, 2, 1, Some(5)));
    /// ```
    pub fn count(&mut self, index: u64) {
        self.received += 1;
        match self.newest_index {
            Some(n) if index <= n => self.reordered += 1,
            Some(n) => {
                self.lost += index - n - 1;
                self.newest_index = Some(index);
            }
            None => self.newest_index = Some(index),
        }
    }
}

/// The reader of one stream. Poll [`Subscriber::receive`] every cycle (no WaitSet on the RT
/// path: it was measured to allocate per wake-up).
pub struct Subscriber<M: Message> {
    inner: IoxSubscriber<ipc::Service, M, ()>,
    factory: IoxPortFactory<ipc::Service, M, ()>,
    service: String,
    stats: Cell<StreamStats>,
}

impl<M: Message> Subscriber<M> {
    /// The oldest sample not yet received, copied out of shared memory (the chunk is released
    /// at once), or `None` if there is none.
    pub fn receive(&self) -> Result<Option<M>, BridgeError> {
        match self.inner.receive() {
            Ok(Some(sample)) => {
                let mut stats = self.stats.get();
                stats.count(sample.sent_index());
                self.stats.set(stats);
                Ok(Some(*sample))
            }
            Ok(None) => Ok(None),
            Err(e) => Err(BridgeError::Transfer {
                service: self.service.clone(),
                operation: "receive",
                cause: format!("{e:?}"),
            }),
        }
    }

    /// Publishers of the stream that exist now (in any process).
    pub fn peers(&self) -> usize {
        self.factory.dynamic_config().number_of_publishers()
    }

    /// Builds the connection to the publisher that exists now (see
    /// [`Publisher::connect`]).
    pub fn connect(&self) -> Result<(), BridgeError> {
        update_connections(&self.inner, &self.service)
    }

    /// What this subscriber counted of its stream so far.
    pub fn stats(&self) -> StreamStats {
        self.stats.get()
    }

    /// Receives everything pending and returns the newest sample, if any. For streams where
    /// only the latest value matters (the plant state in the controller).
    pub fn latest(&self) -> Result<Option<M>, BridgeError> {
        let mut newest = None;
        while let Some(m) = self.receive()? {
            newest = Some(m);
        }
        Ok(newest)
    }

    /// Receives everything pending into `link` (sequence checks, emulated delay and loss);
    /// returns how many samples arrived.
    pub fn receive_into<const CAP: usize>(
        &self,
        link: &mut crate::DelayedLink<M, CAP>,
    ) -> Result<usize, BridgeError> {
        let mut count = 0;
        while let Some(m) = self.receive()? {
            link.arrive(m);
            count += 1;
        }
        Ok(count)
    }

    /// The full service name.
    pub fn service(&self) -> &str {
        &self.service
    }
}

/// iceoryx2's `update_connections` on `port`, its failure as a [`BridgeError`].
fn update_connections(port: &impl UpdateConnections, service: &str) -> Result<(), BridgeError> {
    port.update_connections()
        .map_err(|e| BridgeError::Transfer {
            service: service.to_string(),
            operation: "connect",
            cause: format!("{e:?}"),
        })
}

/// A port whose peers can be counted and connected before a real-time loop starts.
pub trait Port {
    /// Peers of the stream that exist now (subscribers of a publisher, publishers of a
    /// subscriber).
    fn peers(&self) -> usize;
    /// Builds the connections to the peers that exist now.
    fn connect(&self) -> Result<(), BridgeError>;
    /// The full service name.
    fn service(&self) -> &str;
}

impl<M: Message> Port for Publisher<M> {
    fn peers(&self) -> usize {
        Publisher::peers(self)
    }
    fn connect(&self) -> Result<(), BridgeError> {
        Publisher::connect(self)
    }
    fn service(&self) -> &str {
        Publisher::service(self)
    }
}

impl<M: Message> Port for Subscriber<M> {
    fn peers(&self) -> usize {
        Subscriber::peers(self)
    }
    fn connect(&self) -> Result<(), BridgeError> {
        Subscriber::connect(self)
    }
    fn service(&self) -> &str {
        Subscriber::service(self)
    }
}

/// Waits (polling every millisecond) until every port in `ports` has a peer, or until
/// CLOCK_MONOTONIC `deadline_ns`, then connects every port to the peers it has. Returns
/// the services that had no peer by the deadline (empty: all connected), so that the
/// first sends and receives of the loop find their connections built.
pub fn connect_all(ports: &[&dyn Port], deadline_ns: i64) -> Result<Vec<String>, BridgeError> {
    while ports.iter().any(|p| p.peers() == 0) && monotonic_ns() < deadline_ns {
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    for p in ports {
        p.connect()?;
    }
    Ok(ports
        .iter()
        .filter(|p| p.peers() == 0)
        .map(|p| p.service().to_string())
        .collect())
}
