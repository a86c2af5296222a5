#!/usr/bin/env python3
"""Where two recordings of a walk on the same course part, e.g. a real-time walk and its
lockstep walk (issue 12 asks them to be the same). For every impact both planned from: how far
apart the measured touchdown states are, how far apart the plans' footholds are, and each plan's
status and iterations, the map it was planned on and the planner's warnings.

    python3 tools/where-walks-part.py LOCKSTEP/walk.mcap REALTIME/walk.mcap [--first TOL_M]

The recordings come from `footfall campaign ... --keep-all --out DIR` (DIR/<model>-<seed>/
walk.mcap). With --first only the first impact whose footholds differ by more than TOL_M is
printed. Needs the `mcap` and `mcap-ros2-support` packages (the test suite's venv has them:
target/py-venv/bin/python).
"""
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def load(path):
    with open(path, "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        impacts, plans, statuses = {}, {}, {}
        for _, channel, _, m in r.iter_decoded_messages():
            topic = channel.topic.split("/", 2)[2]
            if topic == "robot/impact":
                impacts[m.step] = m
            elif topic == "plan":
                plans.setdefault(m.based_on_impact, m)
            elif topic == "planner/status":
                statuses[m.step] = m
    return impacts, plans, statuses


def main():
    args = sys.argv[1:]
    first = None
    if "--first" in args:
        i = args.index("--first")
        first = float(args[i + 1])
        del args[i : i + 2]
    if len(args) != 2:
        sys.exit(__doc__)
    (ia, pa, sa), (ib, pb, sb) = load(args[0]), load(args[1])
    for n in sorted(set(pa) & set(pb)):
        a, b = pa[n], pb[n]
        dx = None
        if n in ia and n in ib:
            dx = max(abs(p - q) for p, q in zip(ia[n].x, ib[n].x))
        m = min(len(a.footholds), len(b.footholds))
        df = max([abs(a.footholds[i] - b.footholds[i]) for i in range(m)] + [0.0])
        if first is not None and df <= first:
            continue
        seq = lambda imp: getattr(imp.get(n), "last_scan_seq", "-")
        warn = "; ".join(sb[n].warnings) if n in sb else ""
        print(
            f"impact {n:3d}: touchdowns {'-' if dx is None else f'{dx:.2e}'} apart, "
            f"footholds {df:.2e} m apart | A {a.status}/{a.iterations} it, map of scan {seq(ia)} "
            f"| B {b.status}/{b.iterations} it, map of scan {seq(ib)} {warn}"
        )
        if first is not None:
            break


if __name__ == "__main__":
    main()
