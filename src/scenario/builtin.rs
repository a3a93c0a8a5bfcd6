//! The built-in scenarios: the files under `scenarios/`, compiled in.

/// The scenario `teleop sim`, `teleop run` and `teleop soak` run by default (the paper's
/// Section IV Experiment 3).
pub const DEFAULT_SCENARIO: &str = "paper-sim-smc-dob";

/// The built-in scenarios: name and file text.
const BUILTIN: [(&str, &str); 13] = [
    (
        "paper-sim-smc-low",
        include_str!("../../scenarios/paper-sim-smc-low.toml"),
    ),
    (
        "paper-sim-smc-high",
        include_str!("../../scenarios/paper-sim-smc-high.toml"),
    ),
    (
        "paper-sim-smc-dob",
        include_str!("../../scenarios/paper-sim-smc-dob.toml"),
    ),
    (
        "paper-exp-smc",
        include_str!("../../scenarios/paper-exp-smc.toml"),
    ),
    (
        "paper-exp-smc-dob",
        include_str!("../../scenarios/paper-exp-smc-dob.toml"),
    ),
    (
        "paper-sim-smc-low-tv",
        include_str!("../../scenarios/paper-sim-smc-low-tv.toml"),
    ),
    (
        "paper-sim-smc-high-tv",
        include_str!("../../scenarios/paper-sim-smc-high-tv.toml"),
    ),
    (
        "paper-sim-smc-dob-tv",
        include_str!("../../scenarios/paper-sim-smc-dob-tv.toml"),
    ),
    (
        "paper-exp-smc-const",
        include_str!("../../scenarios/paper-exp-smc-const.toml"),
    ),
    (
        "paper-exp-smc-dob-const",
        include_str!("../../scenarios/paper-exp-smc-dob-const.toml"),
    ),
    (
        "robust-sim-tv",
        include_str!("../../scenarios/robust-sim-tv.toml"),
    ),
    (
        "robust-sim",
        include_str!("../../scenarios/robust-sim.toml"),
    ),
    (
        "puma560-smc-dob",
        include_str!("../../scenarios/puma560-smc-dob.toml"),
    ),
];

/// The names of the built-in scenarios.
///
/// ```
/// assert!(teleop::scenario::builtin_names().any(|n| n == "paper-sim-smc-dob"));
/// ```
pub fn builtin_names() -> impl Iterator<Item = &'static str> {
    BUILTIN.iter().map(|(name, _)| *name)
}

/// The TOML text of a built-in scenario.
pub fn builtin_text(name: &str) -> Option<&'static str> {
    BUILTIN
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}
