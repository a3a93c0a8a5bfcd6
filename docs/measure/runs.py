#!/usr/bin/env python3
"""10 consecutive default runs (`teleop run --json`) and 10 at 4 kHz for 10 s, each compared
with `teleop sim` of the same settings; prints a Markdown table (docs/architecture.md).
Run from the repository root after `cargo build --release`."""
import json, subprocess, sys, os
BIN = "target/release/teleop"
def sim(extra):
    out = "/tmp/teleop-measure-sim.json"
    subprocess.run([BIN, "sim", "--json", out] + extra, check=True, capture_output=True)
    return json.load(open(out))
def one(i, extra, tag):
    out = f"/tmp/teleop-measure-{tag}-{i}.json"
    p = subprocess.run([BIN, "run", "--json", out] + extra, capture_output=True, text=True)
    r = json.load(open(out))
    return p.returncode, r
for tag, extra in [("default", []), ("4k", ["--rate-hz", "4000", "--duration", "10"])]:
    s = sim(extra)
    srms = s["tracking_rms_rad"]
    print(f"## {tag}: teleop run {' '.join(extra)}  (sim RMS {srms[0]:.4e} / {srms[1]:.3e})")
    print("| run | exit | ok | RMS j1 | RMS j2 | ratio j1 | ratio j2 | late torques | longest silence (periods) s/t/m/f | wake-up max ctl (us) | findings |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for i in range(10):
        code, r = one(i, extra, tag)
        rms = r.get("tracking_rms_rad") or [float("nan")]*2
        sil = {st["stream"]: st["longest_silence_periods"] for st in r["streams"]}
        print(f"| {i+1} | {code} | {r['outcome']['ok']} | {rms[0]:.4e} | {rms[1]:.3e} | {rms[0]/srms[0]:.3f} | {rms[1]/srms[1]:.2f} | {r.get('late_torques')} | "
              f"{sil.get('slave_state')}/{sil.get('torque_cmd')}/{sil.get('master_cmd')}/{sil.get('force_feedback')} | {r['latency_us']['wakeup']['max']} | {'; '.join(r['outcome']['findings'])[:120]} |", flush=True)
