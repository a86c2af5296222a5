"""Decode footfall's CDR messages with mcap-ros2-support, independently of footfall.

Input (argv[1]): a JSON list of {"type": name, "schema": ros2msg text, "cdr": hex, "expected": {...}}.
Every message is decoded from its schema alone and compared field for field (names and values)
with the expected values. Prints one line per message; exits 1 on any mismatch.
"""
import json
import sys

from mcap_ros2._dynamic import generate_dynamic

from decoded import diff, plain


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
