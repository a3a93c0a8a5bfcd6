#!/usr/bin/env bash
# Regenerates every image in docs/ (docs/figures/), from the repository root or anywhere:
#
#     bash docs/figures.sh
#
# 1. the Section IV figures of the built-in scenarios (the paper's, under their own
#    delay, under the Fig. 2 delay and with Table 1's constant one, and the delay-robust
#    law's) and of the robust law under the FIFO arrival model, one directory each
#    (`teleop sim --scenario NAME --plot docs/figures/NAME`), embedded in
#    docs/paper-reproduction.md;
# 2. comparisons of runs on one figure (`teleop compare`) in docs/figures/compare/;
# 3. the latency figure of a short `teleop latency` run in docs/figures/latency/, with its
#    text report, JSON summary and .hgrm file (quoted in docs/results.md).
#
# The simulations are deterministic: the same build gives the same SVG bytes. The latency
# run measures this machine as it is at the time, so its figure and numbers change from
# run to run; docs/results.md says on what machine and when the committed ones were made.
# Override the latency run with LATENCY_ARGS, e.g.
#     LATENCY_ARGS="--rate-hz 4000 --duration 60 --priority 80 --cpu 1" bash docs/figures.sh
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
cargo build --release --quiet -p teleop
teleop="$root/target/release/teleop"
out="docs/figures"
latency_args="${LATENCY_ARGS:---rate-hz 1000 --duration 10 --priority 80 --cpu 1}"

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
rm -rf "$out"
mkdir -p "$out"

# 1. Per scenario: joint{1,2}_{tracking,error,torque,torque_zoom}.svg, plus
#    joint{1,2}_{disturbance,dob_error}.svg for the SMC-DOB runs. The traces are kept
#    (outside docs/) for the comparisons below.
scenarios=(paper-sim-smc-low paper-sim-smc-high paper-sim-smc-dob paper-exp-smc paper-exp-smc-dob
    paper-sim-smc-low-tv paper-sim-smc-high-tv paper-sim-smc-dob-tv
    paper-exp-smc-const paper-exp-smc-dob-const robust-sim-tv robust-sim)
for s in "${scenarios[@]}"; do
    "$teleop" sim --scenario "$s" --trace "$tmp/$s.csv" --plot "$out/$s" > /dev/null
done
"$teleop" sim --scenario scenarios/examples/robust-sim-tv-arrival.toml \
    --trace "$tmp/robust-sim-tv-arrival.csv" --plot "$out/robust-sim-tv-arrival" > /dev/null

# 2. Comparisons.
compare() { # DIR TITLE LABELS QUANTITY JOINT TRACE...
    local dir="$1" title="$2" labels="$3" quantity="$4" joint="$5"
    shift 5
    local traces=()
    for s in "$@"; do traces+=("$tmp/$s.csv"); done
    "$teleop" compare "${traces[@]}" --out "$out/compare/$dir" --title "$title" \
        --labels "$labels" --quantity "$quantity" --joint "$joint" > /dev/null
}
# Figs. 8 vs 11: the torque of SMC with beta = 7 against SMC-DOB with delta = 0.2.
for j in 1 2; do
    compare smc-high-vs-smc-dob "Exp. 2 vs Exp. 3" "Exp. 2: SMC β = 7,Exp. 3: SMC-DOB δ = 0.2" \
        tau "$j" paper-sim-smc-high paper-sim-smc-dob
done
# Figs. 4, 7, 10: the tracking error of the three Section IV experiments.
for j in 1 2; do
    compare section-iv-error "Exp. 1-3" \
        "Exp. 1: SMC β = 0.2,Exp. 2: SMC β = 7,Exp. 3: SMC-DOB δ = 0.2" \
        error "$j" paper-sim-smc-low paper-sim-smc-high paper-sim-smc-dob
done
# Fig. 28 (joint 2's control effort, time-varying delay) and the Section V tracking error,
# on the 2-DOF model.
for q in tau error; do
    compare section-v "Section V settings" "SMC β = 3,SMC-DOB δ = 1.3" \
        "$q" 2 paper-exp-smc paper-exp-smc-dob
done
# The paper's SMC-DOB against the delay-robust one under the Fig. 2 delay. The robust
# trace's q_ref is the reference it tracked; for the paper's target q_m(t - T(t)) the
# paper run's q_ref (the same for every controller) is spliced in: `target.csv` is the
# paper trace with q_s := q_ref (its `q` is the target), `robust-paper.csv` the robust
# trace with q_ref := the target (its `error` is e_paper).
awk -F, -v OFS=, 'NR > 1 { $2 = $4; $3 = $5 } { print }' "$tmp/paper-sim-smc-dob-tv.csv" \
    > "$tmp/target.csv"
paste -d, "$tmp/robust-sim-tv.csv" "$tmp/paper-sim-smc-dob-tv.csv" \
    | awk -F, -v OFS=, -v n="$(head -1 "$tmp/robust-sim-tv.csv" | tr , '\n' | wc -l)" \
        'NR > 1 { $4 = $(n + 4); $5 = $(n + 5) } { NF = n; print }' > "$tmp/robust-paper.csv"
for j in 1 2; do
    compare paper-vs-robust-tv "Fig. 2 delay: SMC-DOB vs robust SMC-DOB" \
        "target q_m(t - T(t)),SMC-DOB (eq. 14),robust SMC-DOB" q "$j" \
        target paper-sim-smc-dob-tv robust-sim-tv
    compare paper-vs-robust-tv "Fig. 2 delay: SMC-DOB vs robust SMC-DOB" \
        "SMC-DOB (eq. 14),robust SMC-DOB" tau "$j" paper-sim-smc-dob-tv robust-sim-tv
    compare paper-vs-robust-tv "Fig. 2 delay: e_paper = q_s - q_m(t - T(t))" \
        "SMC-DOB (eq. 14),robust SMC-DOB" error "$j" paper-sim-smc-dob-tv robust-paper
done

# 3. Latency (no real-time privileges needed: a refused request falls back and says so).
mkdir -p "$out/latency"
# shellcheck disable=SC2086 # LATENCY_ARGS is a list of arguments
"$teleop" latency $latency_args --plot "$out/latency" \
    --json "$out/latency/latency.json" --hgrm "$out/latency/wakeup.hgrm" 2>&1 \
    | tee "$out/latency/latency.txt"

echo "figures: $(find "$out" -name '*.svg' | wc -l) SVG files, $(du -sh "$out" | cut -f1) in $out"
