//! A lock-free, fixed-capacity single-producer single-consumer queue from the real-time
//! thread to a non-real-time one, that counts what it drops.
//!
//! [`TelemetryQueue`] is [`heapless::spsc::Queue`] plus a loss counter. The real-time side
//! holds the [`TelemetryProducer`]: [`push`](TelemetryProducer::push) is two atomic loads,
//! a copy and an atomic store; when the consumer has fallen behind and the queue is full,
//! the item is handed back and the loss is counted (never silent, never blocking). The
//! consumer side reads [`lost`](TelemetryConsumer::lost) to report it.
//!
//! ```
//! use teleop::executor::TelemetryQueue;
//!
//! let mut queue: TelemetryQueue<u32, 4> = TelemetryQueue::new(); // holds 3 items
//! let (mut tx, mut rx) = queue.split();
//! for i in 0..5 {
//!     let _ = tx.push(i); // the last two do not fit
//! }
//! assert_eq!(tx.lost(), 2);
//! let mut got = Vec::new();
//! rx.drain(|x| got.push(x));
//! assert_eq!(got, [0, 1, 2]);
//! assert_eq!(rx.lost(), 2);
//! ```

use std::sync::atomic::{AtomicU64, Ordering};

use heapless::spsc::{Consumer, Producer, Queue};

/// Storage for `N - 1` items of type `T` and the count of items dropped because it was full.
///
/// Large queues belong on the heap (`Box::new(TelemetryQueue::new())`) and outside the
/// real-time loop; [`split`](Self::split) it before the loop starts.
pub struct TelemetryQueue<T, const N: usize> {
    queue: Queue<T, N>,
    lost: AtomicU64,
}

/// The real-time end of a [`TelemetryQueue`].
pub struct TelemetryProducer<'q, T> {
    producer: Producer<'q, T>,
    lost: &'q AtomicU64,
}

/// The non-real-time end of a [`TelemetryQueue`].
pub struct TelemetryConsumer<'q, T> {
    consumer: Consumer<'q, T>,
    lost: &'q AtomicU64,
}

impl<T, const N: usize> TelemetryQueue<T, N> {
    /// An empty queue; `const`, so it can live in a `static`.
    pub const fn new() -> Self {
        Self {
            queue: Queue::new(),
            lost: AtomicU64::new(0),
        }
    }

    /// How many items fit (`N - 1`).
    pub const fn capacity(&self) -> usize {
        N - 1
    }

    /// Splits into the producer (for the real-time thread) and the consumer.
    pub fn split(&mut self) -> (TelemetryProducer<'_, T>, TelemetryConsumer<'_, T>) {
        let (producer, consumer) = self.queue.split();
        (
            TelemetryProducer {
                producer,
                lost: &self.lost,
            },
            TelemetryConsumer {
                consumer,
                lost: &self.lost,
            },
        )
    }
}

impl<T, const N: usize> Default for TelemetryQueue<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T> TelemetryProducer<'_, T> {
    /// Enqueues `item`. Wait-free, no allocation, no system call. When the queue is full
    /// the item is returned and counted as lost.
    #[inline]
    pub fn push(&mut self, item: T) -> Result<(), T> {
        self.producer.enqueue(item).inspect_err(|_| {
            self.lost.fetch_add(1, Ordering::Relaxed);
        })
    }

    /// Items dropped so far because the queue was full.
    pub fn lost(&self) -> u64 {
        self.lost.load(Ordering::Relaxed)
    }
}

impl<T> TelemetryConsumer<'_, T> {
    /// The oldest item, if any.
    pub fn pop(&mut self) -> Option<T> {
        self.consumer.dequeue()
    }

    /// Hands every queued item to `f`, oldest first; returns how many.
    pub fn drain(&mut self, mut f: impl FnMut(T)) -> usize {
        let mut n = 0;
        while let Some(item) = self.consumer.dequeue() {
            f(item);
            n += 1;
        }
        n
    }

    /// Items the producer dropped so far because the queue was full.
    pub fn lost(&self) -> u64 {
        self.lost.load(Ordering::Relaxed)
    }
}
