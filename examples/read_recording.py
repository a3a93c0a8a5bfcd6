#!/usr/bin/env python3
"""Reads a `teleop run --record` recording with Python's standard library only.

The byte layout is docs/recording.md ("The byte layout, version 1"). Prints the header's
scenario and tick grid, the count of each record kind, the first and last step, and
whether the recording is complete; `--json` prints the same as one JSON object.

    python3 examples/read_recording.py run.rec
"""
import json
import struct
import sys
import zlib

TAGS = {1: "master", 2: "state", 3: "plant_braked", 4: "safe_stop", 5: "step",
        6: "event", 127: "end"}


def payload_fields(tag, payload, n):
    """The payload's fields as a dict (f64 vectors as lists)."""
    def f64s(off, count):
        return list(struct.unpack_from("<%dd" % count, payload, off))
    if tag in (1, 2):
        k, now_ns, seq, t_send, t_tick = struct.unpack_from("<QqQqq", payload, 0)
        out = {"k": k, "now_ns": now_ns, "seq": seq, "t_send_ns": t_send, "t_tick_ns": t_tick,
               "q": f64s(40, n), "qd": f64s(40 + 8 * n, n)}
        if tag == 1:
            out["qdd"] = f64s(40 + 16 * n, n)
        else:
            out["force_n"] = f64s(40 + 16 * n, 1)[0]
        return out
    if tag == 3:
        k, t_ns, plant_tick = struct.unpack_from("<QqQ", payload, 0)
        return {"k": k, "t_ns": t_ns, "plant_tick": plant_tick}
    if tag == 4:
        k, cause = struct.unpack_from("<QB", payload, 0)
        return {"k": k, "cause": cause}
    if tag == 5:
        k, t_ns, publish, mode = struct.unpack_from("<QqBB", payload, 0)
        return {"k": k, "t_ns": t_ns, "publish": publish, "mode": mode, "tau": f64s(18, n)}
    if tag == 6:
        k, kind, t_ns, a, b = struct.unpack_from("<QBqQQ", payload, 0)
        return {"k": k, "kind": kind, "t_ns": t_ns, "a": a, "b": b}
    if tag == 127:
        pushed, lost, steps = struct.unpack_from("<QQQ", payload, 0)
        return {"pushed": pushed, "lost": lost, "steps": steps}
    raise ValueError("unknown tag %d" % tag)


def read(path):
    data = open(path, "rb").read()
    if data[:8] != b"TELEOPRC":
        raise ValueError("not a teleop recording")
    version, n, length = struct.unpack_from("<HHI", data, 8)
    if version != 1:
        raise ValueError("format version %d, this reader reads 1" % version)
    end = 16 + length
    (crc,) = struct.unpack_from("<I", data, end)
    if zlib.crc32(data[:end]) != crc:
        raise ValueError("header CRC mismatch")
    header = json.loads(data[16:end].decode("utf-8"))
    at = end + 4
    records, damage, end_record = [], None, None
    while at < len(data):
        if at + 3 > len(data):
            damage = (at, "truncated")
            break
        tag, plen = struct.unpack_from("<BH", data, at)
        if at + 7 + plen > len(data):
            damage = (at, "truncated")
            break
        (crc,) = struct.unpack_from("<I", data, at + 3 + plen)
        if zlib.crc32(data[at:at + 3 + plen]) != crc:
            damage = (at, "crc mismatch")
            break
        fields = payload_fields(tag, data[at + 3:at + 3 + plen], n)
        at += 7 + plen
        if tag == 127:
            end_record = fields
            break
        records.append((TAGS[tag], fields))
    return header, n, records, end_record, damage


def main():
    args = [a for a in sys.argv[1:] if a != "--json"]
    if len(args) != 1:
        sys.exit(__doc__)
    header, n, records, end_record, damage = read(args[0])
    counts = {}
    for kind, _ in records:
        counts[kind] = counts.get(kind, 0) + 1
    steps = [f for kind, f in records if kind == "step"]
    complete = (damage is None and end_record is not None and end_record["lost"] == 0
                and end_record["pushed"] == len(records))
    summary = {
        "joints": n, "scenario": header["scenario"]["origin"], "period_ns": header["period_ns"],
        "t0_ns": header["t0_ns"], "build": header["build"], "counts": counts,
        "first_step": steps[0] if steps else None, "last_step": steps[-1] if steps else None,
        "end": end_record, "damage": damage, "complete": complete,
    }
    if "--json" in sys.argv:
        print(json.dumps(summary))
    else:
        for key, value in summary.items():
            print("%s: %s" % (key, value))


if __name__ == "__main__":
    main()
