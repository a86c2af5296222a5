"""Read a footfall recording with Python's mcap and mcap-ros2-support, independently of footfall.

argv[1]: the MCAP file. argv[2]: JSON {"channels": {key: {"schema": type name, "count": n}},
"messages": [{"topic": key, "publish_time": ns, "fields": {...}}, ...]} with the messages of
each key in the order they were published.

Checks the summary (statistics, channels, schemas: `cdr` messages, `ros2msg` schemas), decodes
every message of the expected channels from the schema text alone and compares it field for
field with the expected values. Prints one line per channel; exits 1 on any mismatch.
"""
import json
import sys
from collections import defaultdict

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from decoded import diff, plain


def main():
    expected = json.load(open(sys.argv[2]))
    want_channels = expected["channels"]
    want = defaultdict(list)
    for m in expected["messages"]:
        want[m["topic"]].append(m)
    problems = []  # summary and channel problems
    bad_messages = 0
    with open(sys.argv[1], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            print("BAD no summary with statistics")
            sys.exit(1)
        total = sum(c["count"] for c in want_channels.values())
        if summary.statistics.message_count < total:
            problems.append(f"summary counts {summary.statistics.message_count} messages, expected at least {total}")
        by_topic = {c.topic: c for c in summary.channels.values()}
        for topic, c in want_channels.items():
            ch = by_topic.get(topic)
            if ch is None:
                problems.append(f"{topic}: no channel in the summary")
                continue
            if ch.message_encoding != "cdr":
                problems.append(f"{topic}: message encoding {ch.message_encoding!r}")
            schema = summary.schemas.get(ch.schema_id)
            if schema is None or schema.encoding != "ros2msg" or schema.name != c["schema"]:
                problems.append(f"{topic}: schema {schema and (schema.name, schema.encoding)!r}, expected {c['schema']!r} in ros2msg")
            n = summary.statistics.channel_message_counts.get(ch.id)
            if n != c["count"]:
                problems.append(f"{topic}: summary counts {n} messages, expected {c['count']}")
        got = defaultdict(list)
        for schema, channel, message, decoded in reader.iter_decoded_messages(topics=list(want_channels)):
            got[channel.topic].append((message, decoded))
    for topic in want_channels:
        g, w = got[topic], want[topic]
        bad = []
        if len(g) != len(w):
            bad.append(f"{len(g)} messages decoded, expected {len(w)}")
        for i, ((msg, dec), exp) in enumerate(zip(g, w)):
            if msg.publish_time != exp["publish_time"]:
                bad.append(f"[{i}] publish_time {msg.publish_time} != {exp['publish_time']}")
            diff(f"[{i}]", plain(dec), exp["fields"], bad)
        print(("ok  " if not bad else "BAD ") + f"{topic} ({len(g)} messages)" + "".join("\n    " + p for p in bad[:20]))
        bad_messages += len(bad)
    for p in problems:
        print("BAD " + p)
    sys.exit(1 if problems or bad_messages else 0)


main()
