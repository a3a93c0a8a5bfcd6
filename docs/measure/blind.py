#!/usr/bin/env python3
"""Issue 24's measurements of `teleop run`: N default 4 kHz runs (`--rate-hz 4000
--duration 10`), then, at 1 kHz (12 s) and at 4 kHz (10 s), a 100 ms sensor dropout
(`[faults] plant_state_stall` at 6 s, in a copy of the default scenario) and a 100 ms
SIGSTOP of the plant process (at about 6 s into the run). Prints a Markdown table per
group: exit code, verdict, max |e| per joint over [2 s, end) (the run's
`tracking_max_rad`), the controller's largest measured |e| as a share of its window, the
blind ticks and longest blind stretch, and the findings. Checks, and says, that no run
exited 0 with max |e| after 2 s above 0.02 rad.

Run from the repository root after `cargo build --release`:
`python3 docs/measure/blind.py [N]` (N = 10 by default)."""
import json, os, signal, subprocess, sys, tempfile, time

BIN = "target/release/teleop"
N = int(sys.argv[1]) if len(sys.argv) > 1 else 10
TMP = tempfile.mkdtemp(prefix="teleop-blind-")
bad = []


def dropout_scenario():
    src = open("scenarios/paper-sim-smc-dob.toml").read()
    path = os.path.join(TMP, "dropout.toml")
    with open(path, "w") as f:
        f.write(src + "\n[faults]\nplant_state_stall = { start_s = 6.0, duration_s = 0.1 }\n")
    return path


def plant_pid(instance, deadline):
    while time.time() < deadline:
        p = subprocess.run(["pgrep", "-f", f"teleop plant .*{instance}"], capture_output=True, text=True)
        pids = [int(x) for x in p.stdout.split()]
        if pids:
            return pids[0]
        time.sleep(0.05)
    return None


def one(tag, i, extra, stop_plant_at_s=None):
    name = "".join(c if c.isalnum() else "-" for c in tag)
    out = os.path.join(TMP, f"{name}-{i}.json")
    instance = f"blind-{name}-{i}-{os.getpid()}"
    cmd = [BIN, "run", "--instance", instance, "--json", out] + extra
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if stop_plant_at_s is not None:
        pid = plant_pid(instance, time.time() + 30)
        if pid is None:
            p.kill()
            return p.wait(), None, ["no plant process found"]
        # The run's tick 0 is about its start-up margin (1.5 s) after the processes start.
        time.sleep(1.5 + stop_plant_at_s)
        os.kill(pid, signal.SIGSTOP)
        time.sleep(0.1)
        os.kill(pid, signal.SIGCONT)
    stdout, _ = p.communicate()
    try:
        r = json.load(open(out))
    except Exception as e:  # a missing result is an error, never a zero
        return p.returncode, None, stdout.splitlines()[:3]
    return p.returncode, r, stdout.splitlines()[:3]


def table(tag, extra, stop_plant_at_s=None, runs=1):
    print(f"\n### {tag}: `teleop run {' '.join(extra)}`" + (f", plant SIGSTOP 100 ms at ~{stop_plant_at_s} s" if stop_plant_at_s else ""))
    print("| run | exit | ok | max \\|e\\| j1, j2 after 2 s (rad) | worst \\|e\\| / window | blind ticks | longest blind (ms) | findings |")
    print("|---|---|---|---|---|---|---|---|")
    for i in range(runs):
        code, r, head = one(tag, i, extra, stop_plant_at_s)
        if r is None:
            print(f"| {i+1} | {code} | - | no results | | | | {' / '.join(head)[:160]} |")
            bad.append((tag, i, "no results"))
            continue
        mx = r.get("tracking_max_rad") or [float("nan")] * 2
        fe = r["safety"]["following_error"]
        share = max(m / w for m, w in zip(fe["max_rad"], fe["window_rad"]))
        b = r["safety"]["blind"]
        findings = "; ".join(r["outcome"]["findings"])
        print(f"| {i+1} | {code} | {r['outcome']['ok']} | {mx[0]:.3e}, {mx[1]:.3e} | {share:.0%} | {b['ticks']} | {b['longest_ms']:.2f} | {findings[:200]} |", flush=True)
        if code == 0 and max(mx) > 0.02:
            bad.append((tag, i, f"exit 0 with max |e| {max(mx):.3g} rad after 2 s"))


table("4 kHz default", ["--rate-hz", "4000", "--duration", "10"], runs=N)
drop = dropout_scenario()
for rate, dur in [("1000", "12"), ("4000", "10")]:
    table(f"dropout {rate} Hz", ["--scenario", drop, "--rate-hz", rate, "--duration", dur])
    table(f"plant SIGSTOP {rate} Hz", ["--rate-hz", rate, "--duration", dur], stop_plant_at_s=6.0)
print()
print("no run exited 0 with max |e| after 2 s above 0.02 rad" if not bad else f"VIOLATIONS: {bad}")
