#!/usr/bin/env python3
"""The joint torques a recorded 5-link walk commanded, against the bridge's effort limits.

Usage: joint-torques.py RUN.mcap [HIP_LIMIT_NM KNEE_LIMIT_NM]   (defaults 7 and 20, the bundled
bridge/config/thesis-robot.json5). Run it with the test venv's python (tools/py-venv.sh).

robot/feedback's `effort` holds the controller's generalized forces Q in absolute coordinates;
the joint torques on the chain's relative angles are tau4 = Q4, tau_i = Q_i + tau_{i+1}
(bridge/src/five_link.rs). Prints, per joint, the largest |tau| and how many ticks exceed the
limit.
"""
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main():
    path = sys.argv[1]
    hip, knee = (float(v) for v in sys.argv[2:4]) if len(sys.argv) >= 4 else (7.0, 20.0)
    names = ["stance knee (theta1)", "stance hip (theta2)", "swing hip (theta3)", "swing knee (theta4)"]
    limits = [knee, hip, hip, knee]
    peak, over, ticks = [0.0] * 4, [0] * 4, 0
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            if not channel.topic.endswith("robot/feedback"):
                continue
            tau = list(msg.effort)
            if len(tau) != 5:
                sys.exit(f"{path}: robot/feedback has {len(tau)} efforts, not the 5-link's 5")
            for b in range(3, -1, -1):
                tau[b] += tau[b + 1]
            ticks += 1
            for i in range(4):
                a = abs(tau[i + 1])
                peak[i] = max(peak[i], a)
                over[i] += a > limits[i]
    if ticks == 0:
        sys.exit(f"{path}: no robot/feedback messages")
    print(f"{ticks} ticks")
    for n, p, o, lim in zip(names, peak, over, limits):
        print(f"{n:22s} max |tau| {p:7.2f} N m, over {lim:g} N m on {o} ticks ({100 * o / ticks:.0f} %)")


if __name__ == "__main__":
    main()
