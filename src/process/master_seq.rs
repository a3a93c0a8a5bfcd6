//! The controller's bookkeeping of the master stream's sequence numbers.

/// Sequence bookkeeping of the master stream: gaps are samples never seen (e.g. a
/// skipped master cycle), repeats and older numbers are counted and not offered.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct SeqCounters {
    pub(super) newest: Option<u64>,
    pub(super) received: u64,
    pub(super) lost: u64,
    pub(super) duplicates: u64,
    pub(super) out_of_order: u64,
}

impl SeqCounters {
    /// Counts `seq`; `false` if it is not newer than the newest seen.
    pub(super) fn accept(&mut self, seq: u64) -> bool {
        self.received += 1;
        match self.newest {
            Some(n) if seq == n => {
                self.duplicates += 1;
                false
            }
            Some(n) if seq < n => {
                self.out_of_order += 1;
                false
            }
            Some(n) => {
                self.lost += seq - n - 1;
                self.newest = Some(seq);
                true
            }
            None => {
                self.newest = Some(seq);
                true
            }
        }
    }
}
