//! Checks on the text a command or an error printed (`common::text`; the test binaries
//! without `mod common;`, and some of plant-sim's, include this file by path).
#![allow(dead_code)] // each includer uses a different subset

use std::fmt::{Debug, Display};

/// `text` contains `needle`; on failure the message shows the needle and all of `text`.
#[track_caller]
pub fn assert_contains(text: &str, needle: &str) {
    assert!(text.contains(needle), "expected `{needle}` in:\n{text}");
}

/// `result` is an error (`why`, the panic's message if it is not) whose message contains
/// each of `needles` ([`assert_contains`]); returns that message.
#[track_caller]
pub fn assert_error_names<T: Debug, E: Display>(
    result: Result<T, E>,
    why: &str,
    needles: &[&str],
) -> String {
    let err = result.expect_err(why).to_string();
    for needle in needles {
        assert_contains(&err, needle);
    }
    err
}
