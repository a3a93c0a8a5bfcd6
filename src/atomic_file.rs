//! The one writer of result files (the processes' `ROLE.json` and `ROLE.csv`, the
//! trace CSV, the JSON of `teleop sim`, `teleop run` and `teleop soak`): each is either
//! complete or absent. It is written to `NAME.tmp`, flushed, `fsync`ed, then renamed to
//! `NAME` (and the directory `fsync`ed), so a process killed mid-write leaves only a
//! `.tmp` and the orchestrator never mistakes half a file for a whole one. A long-running writer calls [`AtomicFile::flush_if_due`] so that the
//! `.tmp` holds everything up to [`FLUSH_INTERVAL`] ago: what a killed process recorded
//! is kept, and read as such ([`read_partial`]).
//!
//! ```
//! use teleop::atomic_file::{AtomicFile, write_atomic, write_json};
//! let dir = std::env::temp_dir().join(format!("results-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).expect("temp dir");
//! write_atomic(&dir.join("a.json"), b"{}\n").expect("write");
//! write_json(&dir.join("c.json"), &[1.5, 2.0]).expect("write");
//! assert_eq!(std::fs::read_to_string(dir.join("c.json")).expect("read"), "[\n  1.5,\n  2.0\n]\n");
//! let mut csv = AtomicFile::create(&dir.join("b.csv")).expect("create");
//! csv.write_line("k,x").expect("write");
//! assert!(!dir.join("b.csv").exists()); // only b.csv.tmp so far
//! csv.finish().expect("rename");
//! assert_eq!(std::fs::read_to_string(dir.join("b.csv")).expect("read"), "k,x\n");
//! std::fs::remove_dir_all(&dir).expect("cleanup");
//! ```
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How often a CSV being written reaches the file, at most.
pub const FLUSH_INTERVAL: Duration = Duration::from_millis(100);

/// The text of `path`, or else of `path.tmp` (a writer that did not finish, e.g. was
/// killed) with a partial last line dropped; `true` when it came from the `.tmp`.
pub fn read_partial(path: &Path) -> io::Result<(String, bool)> {
    match std::fs::read_to_string(path) {
        Ok(text) => Ok((text, false)),
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            let mut text = std::fs::read_to_string(tmp_path(path))?;
            if !text.ends_with('\n')
                && let Some(end) = text.rfind('\n')
            {
                text.truncate(end + 1);
            }
            Ok((text, true))
        }
        Err(e) => Err(e),
    }
}

/// `path` with `.tmp` appended to its file name.
pub fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    path.with_file_name(name)
}

/// Writes `bytes` to `path` atomically (tmp, fsync, rename, fsync of the directory).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.finish().map(|_| ())
}

/// Writes `value` to `path` as pretty-printed JSON with a final newline, atomically as
/// [`write_atomic`] does: every JSON result file goes through here. A value that does not
/// serialise is an error, and nothing is written.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> io::Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(io::Error::other)?;
    write_atomic(path, format!("{text}\n").as_bytes())
}

/// A file being written under `NAME.tmp`; [`AtomicFile::finish`] publishes it as `NAME`.
#[derive(Debug)]
pub struct AtomicFile {
    out: BufWriter<File>,
    tmp: PathBuf,
    path: PathBuf,
    flushed: Instant,
}

impl AtomicFile {
    /// Creates (truncates) `path.tmp`.
    pub fn create(path: &Path) -> io::Result<Self> {
        let tmp = tmp_path(path);
        let file = File::create(&tmp)?;
        Ok(Self {
            out: BufWriter::with_capacity(1 << 16, file),
            tmp,
            path: path.to_path_buf(),
            flushed: Instant::now(),
        })
    }

    /// The final name (where [`finish`](Self::finish) puts the file).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Deletes `NAME.tmp` without renaming it (a file not worth publishing).
    pub fn discard(self) -> io::Result<()> {
        drop(self.out);
        std::fs::remove_file(&self.tmp)
    }

    /// Flushes the buffer to the `.tmp` if the last flush is [`FLUSH_INTERVAL`] ago.
    pub fn flush_if_due(&mut self) -> io::Result<()> {
        if self.flushed.elapsed() >= FLUSH_INTERVAL {
            self.flushed = Instant::now();
            self.out.flush()?;
        }
        Ok(())
    }

    /// Writes `line` and a newline; flushes to the `.tmp` when the last flush is
    /// [`FLUSH_INTERVAL`] ago, so that a writer fed every period keeps its file at most
    /// that far behind.
    pub fn write_line(&mut self, line: &str) -> io::Result<()> {
        self.out.write_all(line.as_bytes())?;
        self.out.write_all(b"\n")?;
        self.flush_if_due()
    }

    /// Flushes, `fsync`s and renames to the final name; returns it.
    pub fn finish(self) -> io::Result<PathBuf> {
        let file = self.out.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        std::fs::rename(&self.tmp, &self.path)?;
        if let Some(dir) = self.path.parent()
            && let Ok(d) = File::open(if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            })
        {
            // Best effort: the rename is durable once the directory is synced.
            let _ = d.sync_all();
        }
        Ok(self.path)
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.out.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}
