//! Checks on the text a command printed (`tests/common/mod.rs` re-exports them; the
//! `teleop run` tests' `run_support` includes this file by path).
#![allow(dead_code)] // each includer uses a different subset

/// `text` contains `needle`; on failure the message shows the needle and all of `text`.
#[track_caller]
pub fn assert_contains(text: &str, needle: &str) {
    assert!(text.contains(needle), "expected `{needle}` in:\n{text}");
}
