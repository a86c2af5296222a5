#!/usr/bin/env python3
"""Compare the footholds of two `footfall campaign --json` runs on the same seeds, e.g. a
lockstep campaign against a real-time one (issue 12 asks a real-time walk to be lockstep's, its
footholds within 1 cm).

    python3 tools/footholds-vs-lockstep.py LOCKSTEP/campaign.json REALTIME/campaign.json [TOL_M]

Prints how many walks keep every foothold within TOL_M (default 0.01 m) with the same number
of steps, the index of the first foothold further off (median and quartiles; a walk within
tolerance counts its length), and the median over walks of the largest difference.
"""
import json
import statistics
import sys


def footholds(walk):
    return (walk.get("report") or {}).get("footholds") or []


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    tol = float(sys.argv[3]) if len(sys.argv) == 4 else 0.01
    a, b = ({w["seed"]: w for w in json.load(open(p))["walks"]} for p in sys.argv[1:3])
    firsts, largest, within = [], [], 0
    for seed in sorted(set(a) & set(b)):
        fa, fb = footholds(a[seed]), footholds(b[seed])
        m = min(len(fa), len(fb))
        if m < 2:
            continue
        d = [abs(x - y) for x, y in zip(fa[:m], fb[:m])]
        first = next((i for i, v in enumerate(d) if v > tol), None)
        within += first is None and len(fa) == len(fb)
        firsts.append(m if first is None else first)
        largest.append(max(d))
    if not firsts:
        sys.exit("no walk with footholds in both runs")
    q = statistics.quantiles(firsts, n=4) if len(firsts) > 1 else [firsts[0]] * 3
    print(
        f"walks {len(firsts)}: all footholds within {tol * 100:g} cm {within}; "
        f"first foothold further off: median {statistics.median(firsts)}, "
        f"quartiles {q[0]:g}-{q[2]:g}; largest difference median "
        f"{statistics.median(largest) * 100:.1f} cm"
    )


if __name__ == "__main__":
    main()
