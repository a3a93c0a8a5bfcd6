#!/usr/bin/env python3
"""Watch a teleop master link from outside, with the official zenoh Python API.

    pip install eclipse-zenoh
    teleop run --master-link zenoh --zenoh-listen tcp/127.0.0.1:7447 &
    python3 examples/zenoh_watch.py --connect tcp/127.0.0.1:7447 --count 100

It subscribes to `teleop/<link>/master_cmd` (`local` for `teleop run --master-link
zenoh`, the `--link` name for `teleop console`/`teleop patient`) and decodes each payload
from the byte layout documented in docs/transport.md: an 8-byte header (magic `TLZ1`,
kind, joints, clock, reserved), then seq (u64), t_send_ns (i64), sent_index (u64) and
q, qd, qdd (N little-endian f64 each). It prints one line per sample, or with --json one
JSON object per sample on stdout (the test tests/zenoh_link.rs reads those).
"""

import argparse
import json
import struct
import sys
import time

import zenoh

HEADER = struct.Struct("<4sBBBB")
STAMPS = struct.Struct("<QqQ")
KIND_MASTER_CMD = 1
CLOCKS = {0: "monotonic", 1: "realtime", 2: "tai"}


def decode_master_cmd(payload: bytes) -> dict:
    """One master command from its zenoh payload (docs/transport.md)."""
    magic, kind, joints, clock, _reserved = HEADER.unpack_from(payload, 0)
    if magic != b"TLZ1" or kind != KIND_MASTER_CMD:
        raise ValueError(f"not a master command: magic {magic!r}, kind {kind}")
    expected = HEADER.size + STAMPS.size + 3 * 8 * joints
    if len(payload) != expected:
        raise ValueError(f"{len(payload)} bytes, expected {expected} for {joints} joints")
    seq, t_send_ns, sent_index = STAMPS.unpack_from(payload, HEADER.size)
    values = struct.unpack_from(f"<{3 * joints}d", payload, HEADER.size + STAMPS.size)
    return {
        "seq": seq,
        "t_send_ns": t_send_ns,
        "sent_index": sent_index,
        "clock": CLOCKS.get(clock, f"unknown {clock}"),
        "q": list(values[0:joints]),
        "qd": list(values[joints:2 * joints]),
        "qdd": list(values[2 * joints:3 * joints]),
        # The exact IEEE-754 bits of q (a JSON reader may round a decimal's last bit).
        "q_bits": [int.from_bytes(struct.pack("<d", x), "little") for x in values[0:joints]],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--connect", required=True, help="zenoh endpoint, e.g. tcp/127.0.0.1:7447")
    ap.add_argument("--link", default="local", help="link name (teleop/<link>/...)")
    ap.add_argument("--count", type=int, default=100, help="samples to read, then exit")
    ap.add_argument("--timeout", type=float, default=30.0, help="give up after this many s")
    ap.add_argument("--json", action="store_true", help="one JSON object per sample")
    args = ap.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([args.connect]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    with zenoh.open(conf) as session:
        sub = session.declare_subscriber(f"teleop/{args.link}/master_cmd")
        deadline = time.monotonic() + args.timeout
        seen = 0
        while seen < args.count:
            if time.monotonic() > deadline:
                print(f"zenoh_watch: only {seen} of {args.count} samples in {args.timeout} s",
                      file=sys.stderr)
                return 1
            sample = sub.try_recv()
            if sample is None:
                time.sleep(0.001)
                continue
            cmd = decode_master_cmd(sample.payload.to_bytes())
            seen += 1
            if args.json:
                print(json.dumps(cmd), flush=True)
            else:
                q = ", ".join(f"{x:+.6f}" for x in cmd["q"])
                print(f"seq {cmd['seq']:>7}  q_m = [{q}] rad  ({cmd['clock']} stamp {cmd['t_send_ns']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
