#!/usr/bin/env python3
"""The comparisons of scripts/behaviour-diff.

    behaviour_diff.py metrics OLD.json NEW.json   # metrics.json / eval.json rows
    behaviour_diff.py mcap OLD NEW                 # two .mcap files, or two dirs of them
    behaviour_diff.py replay SUMMARY.json LABEL    # a `convoi replay --json` summary
Exits 1 when something differs (beyond step timings and float rounding)."""
import json
import pathlib
import sys

TIMING = {"step_median_us", "step_p99_us"}


def metrics(a_path, b_path):
    a, b = json.load(open(a_path)), json.load(open(b_path))
    if len(a) != len(b):
        print(f"{b_path}: {len(a)} rows before, {len(b)} after")
        return 1
    same = rounding = 0
    rounded, different = {}, []
    for ra, rb in zip(a, b):
        key = (ra.get("scenario"), ra.get("method"), ra.get("seed"))
        for k in sorted(set(ra) | set(rb)):
            if k in TIMING:
                continue
            va, vb = ra.get(k), rb.get(k)
            if va == vb:
                same += 1
            elif isinstance(va, float) and isinstance(vb, float) and abs(va - vb) <= 1e-9:
                rounding += 1
                rounded.setdefault(k, []).append((key, va, vb))
            else:
                different.append((key, k, va, vb))
    print(f"{b_path}: {len(a)} rows; {same} fields identical, {rounding} differ by float rounding only, {len(different)} differ (step timings left out)")
    for k, v in rounded.items():
        print(f"  rounding only: {k} in {len(v)} rows, e.g. {v[0][0]}: {v[0][1]!r} -> {v[0][2]!r}")
    for d in different:
        print(f"  differs: {d[0]} {d[1]}: {d[2]!r} -> {d[3]!r}")
    return 1 if different else 0


def messages(path):
    from mcap.reader import make_reader
    with open(path, "rb") as f:
        return [(ch.topic, m.log_time, bytes(m.data)) for _, ch, m in make_reader(f).iter_messages()]


def mcap(a, b):
    a, b = pathlib.Path(a), pathlib.Path(b)
    pairs = [(a, b)] if a.is_file() else [(p, b / p.name) for p in sorted(a.glob("*.mcap"))]
    same = 0
    for pa, pb in pairs:
        ma, mb = messages(pa), messages(pb)
        if ma == mb:
            same += 1
            continue
        first = next((i for i, (x, y) in enumerate(zip(ma, mb)) if x != y), min(len(ma), len(mb)))
        sa, sb = set(ma), set(mb)
        only_a = sorted({t for _, t, _ in sa - sb}); only_b = sorted({t for _, t, _ in sb - sa})
        print(f"  {pa.name}: {len(ma)} messages before, {len(mb)} after; the first {first} alike; "
              f"only before: {len(sa - sb)} at log times {[t / 1e9 for t in only_a[:4]]} s; "
              f"only after: {len(sb - sa)} at {[t / 1e9 for t in only_b[:4]]} s")
    print(f"{b}: {same} of {len(pairs)} recordings identical message for message (topic, log time, bytes, order)")
    return 0 if same == len(pairs) else 1


def replay(path, label):
    d = json.load(open(path))
    ok = d["compared"] > 0 and d["identical"] == d["compared"] and d["queries"]["first_difference"] is None
    print(f"replay of the {label}: {d['identical']} of {d['compared']} twists identical bit for bit, "
          f"{d['paths']} paths, queries {d['queries']['replayed_queries']}/{d['queries']['recorded_queries']}"
          f"{'' if ok else ' — DIFFERS'}")
    return 0 if ok else 1


if __name__ == "__main__":
    kind, *args = sys.argv[1:]
    sys.exit({"metrics": metrics, "mcap": mcap, "replay": replay}[kind](*args))
