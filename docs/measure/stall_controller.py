#!/usr/bin/env python3
"""A `teleop run` whose controller process (or `--role plant|master`) is stopped
(SIGSTOP) for a while, then let go (SIGCONT), as tests/faults_stall.rs does: prints the
freeze as the run recorded it (the longest gap in the stopped process's CSV), the plant's
stale-command reaction (plant.json) and the max |e| per joint from the trace before and
after the freeze (docs/safety.md, section 3). With `--replay` it also runs `teleop sim
--timing-of` on the run and prints its verdict.

    python3 docs/measure/stall_controller.py BIN [--rate-hz R] [--duration S]
        [--at S] [--stall-ms MS] [--runs N] [--tag TAG] [--role ROLE]
        [--scenario FILE] [--replay]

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
ap.add_argument("--role", default="controller")
ap.add_argument("--scenario")
ap.add_argument("--replay", action="store_true")
ap.add_argument("--repeat", type=int, default=1, help="stops, one every --every-ms")
ap.add_argument("--every-ms", type=float, default=0.0)
ap.add_argument("--reprocess", action="store_true",
                help="re-read the runs of --tag instead of running them")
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


def sim_errors():
    """e = q_s - q_ref per joint at each tick of `teleop sim` with the run's settings."""
    path = f"/tmp/teleop-measure-{a.tag}-sim.csv"
    scenario = ["--scenario", a.scenario] if a.scenario else []
    subprocess.run([a.bin, "sim", "--duration", str(a.duration), "--rate-hz", str(int(a.rate_hz)),
                    "--trace", path] + scenario, check=True, capture_output=True)
    rows = list(csv.DictReader(open(path)))
    joints = sum(1 for h in rows[0] if h.startswith("q_s_"))
    return [{r["t"]: float(r[f"q_s_{j}"]) - float(r[f"q_ref_{j}"]) for r in rows}
            for j in range(1, joints + 1)]


SIM = None


def one(i):
    out = f"/tmp/teleop-measure-{a.tag}-{i}"
    if a.reprocess:
        return measure(out, None, None)
    subprocess.run(["rm", "-rf", out])
    os.makedirs(out)
    cmd = [a.bin, "run", "--instance", f"m-{a.tag}-{os.getpid()}-{i}", "--out", out,
           "--json", f"{out}/run.json", "--trace", f"{out}/trace.csv",
           "--duration", str(a.duration), "--rate-hz", str(int(a.rate_hz)),
           "--startup-margin", str(MARGIN)]
    scenario = ["--scenario", a.scenario] if a.scenario else []
    cmd += scenario
    start = time.monotonic()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    kids = {}
    while len(kids) < 3 and time.monotonic() - start < 10:
        kids = {k: v for k, v in children(p.pid).items() if k in ("plant", "controller", "master")}
        time.sleep(0.01)
    time.sleep(max(0.0, start + MARGIN + a.at - time.monotonic()))
    for n in range(a.repeat):
        t_stop = time.monotonic()
        os.kill(kids[a.role], signal.SIGSTOP)
        time.sleep(a.stall_ms / 1000.0)
        os.kill(kids[a.role], signal.SIGCONT)
        if n + 1 < a.repeat:
            time.sleep(max(0.0, t_stop + a.every_ms / 1000.0 - time.monotonic()))
    p.communicate()
    return measure(out, p.returncode, cmd)


def measure(out, code, cmd):
    global SIM
    scenario = ["--scenario", a.scenario] if a.scenario else []
    if SIM is None:
        SIM = sim_errors()
    if a.role == "plant":
        # The plant writes every tick; its stall is where its states stopped reaching
        # the controller (the longest run of one state_seq).
        rows = list(csv.DictReader(open(f"{out}/controller.csv")))
        seqs = [(int(r["k"]), int(r["state_seq"])) for r in rows if r["state_seq"]]
        runs, first = [], 0
        for j in range(1, len(seqs) + 1):
            if j == len(seqs) or seqs[j][1] != seqs[first][1]:
                runs.append((seqs[first][1], seqs[j - 1][0] - seqs[first][1]))
                first = j
        gap_at, gap = max(runs, key=lambda r: r[1])
        rows = None
    else:
        rows = list(csv.DictReader(open(f"{out}/{a.role}.csv")))
    if rows is not None:
        ks = [int(r["k"]) for r in rows]
        gap_at, gap = max(((ks[j], ks[j + 1] - ks[j] - 1) for j in range(len(ks) - 1)),
                          key=lambda g: g[1])
    period = 1.0 / a.rate_hz
    t_freeze = (gap_at + 1) * period
    trace = list(csv.DictReader(open(f"{out}/trace.csv")))
    t = column(trace, "t")
    plant = json.load(open(f"{out}/plant.json"))
    run = json.load(open(f"{out}/run.json"))
    res = {"exit": code if code is not None else ("1" if not run["outcome"]["ok"] else "0"),
           "ok": run["outcome"]["ok"], "freeze_s": t_freeze,
           "freeze_periods": gap, "findings": run["outcome"]["findings"],
           "damped_ticks": (plant.get("drive") or {}).get("damped_ticks"),
           "brake": plant["brake"]["engaged_at_tick"], "late_torques": plant["late_torques"]}
    res["joints"] = len(SIM)
    for j in range(1, len(SIM) + 1):
        r = column(trace, f"q_ref_{j}")
        err = [abs(q - qr) for q, qr in zip(column(trace, f"q_s_{j}"), r)]
        before = [x for tt, x in zip(t, err) if 2.0 <= tt < t_freeze]
        after = [(x, tt) for tt, x in zip(t, err) if tt >= t_freeze]
        m = max(after)
        res[f"e{j}_before"] = max(before) if before else float("nan")
        res[f"e{j}_after"] = m[0]
        res[f"e{j}_after_at"] = m[1]
        res[f"e{j}_end"] = err[-1]
        # The freeze's own effect: the run's e against the simulator's, tick by tick.
        dev = [(abs(float(row[f"q_s_{j}"]) - float(row[f"q_ref_{j}"]) - SIM[j - 1][row["t"]]),
                float(row["t"])) for row in trace if float(row["t"]) >= t_freeze]
        res[f"d{j}"] = max(dev)
    res["replay"] = ""
    if a.replay:
        rp = subprocess.run([a.bin, "sim", "--timing-of", out, "--duration", str(a.duration),
                             "--rate-hz", str(int(a.rate_hz))] + scenario,
                            capture_output=True, text=True)
        res["replay"] = (rp.stdout.splitlines() or [rp.stderr.strip()])[0][:90]
    return res


print(f"# {a.bin}: --rate-hz {int(a.rate_hz)} --duration {a.duration}, {a.role} SIGSTOP "
      f"{a.stall_ms:.0f} ms at ~{a.at} s")
print("| run | exit | ok | freeze at (s) | periods | max abs e_j [2 s, freeze) | "
      "max abs e_j after the freeze (at s) | abs e_j at the end | "
      "max abs (e_j - e_j of teleop sim) after the freeze (at s) | damped ticks | brake | "
      "findings | replay |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for i in range(a.runs):
    r = one(i)
    js = range(1, r["joints"] + 1)
    before = ", ".join(f"{r[f'e{j}_before']:.2e}" for j in js)
    after = ", ".join(f"{r[f'e{j}_after']:.2e} ({r[f'e{j}_after_at']:.2f})" for j in js)
    end = ", ".join(f"{r[f'e{j}_end']:.1e}" for j in js)
    dev = ", ".join(f"{r[f'd{j}'][0]:.2e} ({r[f'd{j}'][1]:.2f})" for j in js)
    print(f"| {i + 1} | {r['exit']} | {r['ok']} | {r['freeze_s']:.3f} | {r['freeze_periods']} | "
          f"{before} | {after} | {end} | {dev} | {r['damped_ticks']} | {r['brake']} | "
          f"{'; '.join(r['findings'])[:100]} | {r['replay']} |", flush=True)
