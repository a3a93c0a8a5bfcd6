#!/usr/bin/env python3
"""A `teleop run` whose controller process is stopped (SIGSTOP) for a while, then let go
(SIGCONT), as tests/faults_stall.rs does: prints the freeze as the run recorded it (the
longest gap in controller.csv), the plant's stale-command reaction (plant.json) and the
max |e| per joint from the trace before and after the freeze (docs/safety.md, section 3).

    python3 docs/measure/stall_controller.py BIN [--rate-hz R] [--duration S]
        [--at S] [--stall-ms MS] [--runs N] [--tag TAG]

BIN is a teleop binary (e.g. target/release/teleop); `--at` is the simulated time the
controller is stopped at (approximately: the start-up margin is slept, and the run's own
files say when the freeze really was)."""
import argparse, csv, json, os, signal, subprocess, sys, time

ap = argparse.ArgumentParser()
ap.add_argument("bin")
ap.add_argument("--rate-hz", type=float, default=1000.0)
ap.add_argument("--duration", type=float, default=10.0)
ap.add_argument("--at", type=float, default=5.0)
ap.add_argument("--stall-ms", type=float, default=100.0)
ap.add_argument("--runs", type=int, default=1)
ap.add_argument("--tag", default="stall")
a = ap.parse_args()
MARGIN = 1.5


def children(pid):
    kids = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            stat = open(f"/proc/{d}/stat").read()
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            if ppid != pid:
                continue
            args = open(f"/proc/{d}/cmdline", "rb").read().split(b"\0")
            kids[args[1].decode()] = int(d)
        except (OSError, IndexError, ValueError):
            pass
    return kids


def column(rows, name):
    return [float(r[name]) if r[name] != "" else float("nan") for r in rows]


def one(i):
    out = f"/tmp/teleop-measure-{a.tag}-{i}"
    subprocess.run(["rm", "-rf", out])
    os.makedirs(out)
    cmd = [a.bin, "run", "--instance", f"m-{a.tag}-{os.getpid()}-{i}", "--out", out,
           "--json", f"{out}/run.json", "--trace", f"{out}/trace.csv",
           "--duration", str(a.duration), "--rate-hz", str(int(a.rate_hz)),
           "--startup-margin", str(MARGIN)]
    start = time.monotonic()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    kids = {}
    while len(kids) < 3 and time.monotonic() - start < 10:
        kids = {k: v for k, v in children(p.pid).items() if k in ("plant", "controller", "master")}
        time.sleep(0.01)
    time.sleep(max(0.0, start + MARGIN + a.at - time.monotonic()))
    os.kill(kids["controller"], signal.SIGSTOP)
    time.sleep(a.stall_ms / 1000.0)
    os.kill(kids["controller"], signal.SIGCONT)
    stdout, stderr = p.communicate()
    rows = list(csv.DictReader(open(f"{out}/controller.csv")))
    ks = [int(r["k"]) for r in rows]
    gap_at, gap = max(((ks[j], ks[j + 1] - ks[j] - 1) for j in range(len(ks) - 1)), key=lambda g: g[1])
    period = 1.0 / a.rate_hz
    t_freeze = (gap_at + 1) * period
    trace = list(csv.DictReader(open(f"{out}/trace.csv")))
    t = column(trace, "t")
    plant = json.load(open(f"{out}/plant.json"))
    run = json.load(open(f"{out}/run.json"))
    res = {"exit": p.returncode, "ok": run["outcome"]["ok"], "freeze_s": t_freeze,
           "freeze_periods": gap, "findings": run["outcome"]["findings"],
           "damped_ticks": (plant.get("drive") or {}).get("damped_ticks"),
           "brake": plant["brake"]["engaged_at_tick"], "late_torques": plant["late_torques"]}
    for j in (1, 2):
        r = column(trace, f"q_ref_{j}")
        err = [abs(q - qr) for q, qr in zip(column(trace, f"q_s_{j}"), r)]
        before = [x for tt, x in zip(t, err) if 2.0 <= tt < t_freeze]
        after = [(x, tt) for tt, x in zip(t, err) if tt >= t_freeze]
        m = max(after)
        res[f"e{j}_before"] = max(before) if before else float("nan")
        res[f"e{j}_after"] = m[0]
        res[f"e{j}_after_at"] = m[1]
        res[f"e{j}_end"] = err[-1]
    return res


print(f"# {a.bin}: --rate-hz {int(a.rate_hz)} --duration {a.duration}, controller SIGSTOP "
      f"{a.stall_ms:.0f} ms at ~{a.at} s")
print("| run | exit | ok | freeze at (s) | periods | max abs e1 [2 s, freeze) | max abs e2 [2 s, freeze) | "
      "max abs e1 after (at s) | max abs e2 after (at s) | e1, e2 at the end | damped ticks | brake | findings |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for i in range(a.runs):
    r = one(i)
    print(f"| {i + 1} | {r['exit']} | {r['ok']} | {r['freeze_s']:.3f} | {r['freeze_periods']} | "
          f"{r['e1_before']:.3e} | {r['e2_before']:.3e} | {r['e1_after']:.3e} ({r['e1_after_at']:.3f}) | "
          f"{r['e2_after']:.3e} ({r['e2_after_at']:.3f}) | {r['e1_end']:.2e}, {r['e2_end']:.2e} | "
          f"{r['damped_ticks']} | {r['brake']} | {'; '.join(r['findings'])[:100]} |", flush=True)
