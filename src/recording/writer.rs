//! Writing a recording, on the non-real-time side.
//!
//! The controller's cycle pushes [`Entry`] values into its telemetry queue (a copy, no
//! allocation, no system call); the monitor thread hands them to a [`RecordWriter`],
//! which encodes and writes them to the file, flushing at least every
//! [`FLUSH_INTERVAL`]. The file is written in place, not through a `.tmp`: a killed
//! controller leaves a readable recording without its end record, which
//! `teleop replay` reads as incomplete.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::format::{Entry, Header, encode_entry, encode_header};
use crate::atomic_file::FLUSH_INTERVAL;

/// An open recording.
pub struct RecordWriter<const N: usize> {
    path: PathBuf,
    out: BufWriter<File>,
    buf: Vec<u8>,
    written: u64,
    bytes: u64,
    last_flush: Instant,
    error: Option<String>,
}

impl<const N: usize> RecordWriter<N> {
    /// Creates (or truncates) `path` and writes the header.
    pub fn create(path: &Path, header: &Header) -> Result<Self, String> {
        let joints = u16::try_from(N).map_err(|_| format!("{N} joints"))?;
        let file = File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut out = BufWriter::with_capacity(1 << 16, file);
        let head = encode_header(header, joints);
        out.write_all(&head)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            out,
            buf: Vec::with_capacity(256),
            written: 0,
            bytes: head.len() as u64,
            last_flush: Instant::now(),
            error: None,
        })
    }

    /// Appends one record; after a write error the rest is dropped and the error kept.
    pub fn write(&mut self, entry: &Entry<N>) {
        if self.error.is_some() {
            return;
        }
        self.buf.clear();
        encode_entry(entry, &mut self.buf);
        if let Err(e) = self.out.write_all(&self.buf) {
            self.error = Some(format!("{}: {e}", self.path.display()));
            return;
        }
        self.written += 1;
        self.bytes += self.buf.len() as u64;
        if self.last_flush.elapsed() >= FLUSH_INTERVAL {
            self.last_flush = Instant::now();
            if let Err(e) = self.out.flush() {
                self.error = Some(format!("{}: {e}", self.path.display()));
            }
        }
    }

    /// Records written so far (the end record not counted).
    pub fn written(&self) -> u64 {
        self.written
    }

    /// Writes the end record (`pushed` by the cycle, `lost` by the queue, `steps`),
    /// flushes and syncs. Returns the file's size, or the first write error.
    pub fn finish(mut self, pushed: u64, lost: u64, steps: u64) -> Result<u64, String> {
        self.write(&Entry::End {
            pushed,
            lost,
            steps,
        });
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let file = self
            .out
            .into_inner()
            .map_err(|e| format!("{}: {}", self.path.display(), e.error()))?;
        file.sync_all()
            .map_err(|e| format!("{}: {e}", self.path.display()))?;
        Ok(self.bytes)
    }
}
