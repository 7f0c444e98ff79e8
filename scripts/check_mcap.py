#!/usr/bin/env python3
"""Manual interop check: read ndrisk MCAP trips with the official `mcap` Python package (pip install mcap).

Usage: python3 scripts/check_mcap.py FILE.mcap [...]

For each file: prints the summary (if any), the schemas (name, encoding), the channels (topic, message encoding,
message count), decodes every message as JSON and checks the required fields of the embedded JSON Schema.
Exits non-zero on any failure. Not run by `cargo test` (the Rust tests must not need Python).
"""
import json
import sys

from mcap.reader import make_reader


def check(path):
    counts = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is not None:
            st = summary.statistics
            print(f"{path}: summary: {st.message_count if st else '?'} messages, "
                  f"{len(summary.chunk_indexes)} chunk index(es)")
            for s in summary.schemas.values():
                print(f"  schema {s.id}: {s.name} encoding={s.encoding} ({len(s.data)} bytes)")
            for c in summary.channels.values():
                n = st.channel_message_counts.get(c.id) if st else None
                print(f"  channel {c.id}: {c.topic} message_encoding={c.message_encoding} messages={n} "
                      f"metadata={dict(c.metadata)}")
        else:
            print(f"{path}: no summary section")
        for m in reader.iter_metadata():
            print(f"  metadata {m.name}: {dict(m.metadata)}")
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            assert schema.encoding == "jsonschema", schema.encoding
            assert channel.message_encoding == "json", channel.message_encoding
            required = json.loads(schema.data).get("required", [])
            obj = json.loads(message.data)
            missing = [k for k in required if k not in obj]
            assert not missing, f"{channel.topic} message {message.sequence}: missing {missing}"
            assert abs(obj["t"] * 1e9 - message.log_time) <= 1 or obj["t"] <= 0, (obj["t"], message.log_time)
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    print(f"  decoded: {counts}")


def main():
    if len(sys.argv) < 2:
        print(__doc__)
        return 2
    for p in sys.argv[1:]:
        check(p)
    print("OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())
