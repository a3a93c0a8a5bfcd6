//! # shm-bridge
//!
//! Timestamped samples over iceoryx2 shared memory, with network-delay emulation.
