"""Decode footfall's CDR messages with mcap-ros2-support, independently of footfall.

Input (argv[1]): a JSON list of {"type": name, "schema": ros2msg text, "cdr": hex, "expected": {...}}.
Every message is decoded from its schema alone and compared field for field (names and values)
with the expected values. Prints one line per message; exits 1 on any mismatch.
"""
import json
import math
import sys

from mcap_ros2._dynamic import generate_dynamic


def plain(v):
    if isinstance(v, (bytes, bytearray)):
        return list(v)
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if hasattr(v, "__slots__") or hasattr(v, "__dict__"):
        names = getattr(v, "__slots__", None) or list(vars(v))
        return {n: plain(getattr(v, n)) for n in names if not n.startswith("_")}
    return v


def diff(path, got, want, out):
    if isinstance(want, dict):
        if not isinstance(got, dict):
            out.append(f"{path}: decoded {got!r}, expected a message")
            return
        if set(got) != set(want):
            out.append(f"{path}: fields {sorted(got)} != {sorted(want)}")
        for k in want:
            if k in got:
                diff(f"{path}.{k}", got[k], want[k], out)
    elif isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            out.append(f"{path}: {got!r} != {want!r}")
            return
        for i, (g, w) in enumerate(zip(got, want)):
            diff(f"{path}[{i}]", g, w, out)
    elif isinstance(want, float) or isinstance(got, float):
        if not (got == want or (math.isnan(got) and math.isnan(want))):
            out.append(f"{path}: {got!r} != {want!r}")
    elif got != want:
        out.append(f"{path}: {got!r} != {want!r}")


def main():
    cases = json.load(open(sys.argv[1]))
    bad = 0
    for c in cases:
        decoders = generate_dynamic(c["type"], c["schema"])
        msg = decoders[c["type"]](bytes.fromhex(c["cdr"]))
        problems = []
        diff(c["type"], plain(msg), c["expected"], problems)
        print(("ok  " if not problems else "BAD ") + c["type"] + "".join("\n    " + p for p in problems))
        bad += bool(problems)
    sys.exit(1 if bad else 0)


main()
