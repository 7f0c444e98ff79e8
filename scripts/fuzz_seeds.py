#!/usr/bin/env python3
"""Small uncompressed MCAP seeds for the `mcap_trip` fuzz target (scripts/fuzz.sh), from the foreign and preset
fixtures and one synthetic trip in ndrisk's own layout: the same schemas and channels, the first N messages of each channel, chunks without compression and
small (so that libFuzzer's mutations reach the message decoders instead of breaking a zstd stream first).

    python3 scripts/fuzz_seeds.py OUT_DIR [N]        (needs `pip install mcap`; default N = 3)
"""
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

repo = Path(__file__).resolve().parent.parent
out = Path(sys.argv[1])
n_per_channel = int(sys.argv[2]) if len(sys.argv) > 2 else 3
out.mkdir(parents=True, exist_ok=True)
sources = (
    sorted((repo / "fixtures/foreign").glob("*.mcap"))
    + sorted((repo / "fixtures/presets").glob("*.mcap"))
    # ndrisk's own layout (JSON messages), for the JSON fast path.
    + [repo / "fixtures/synth/mcap/trip_0000.mcap"]
)
for src in sources:
    with open(src, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        dst = out / f"seed-small-{src.stem}.mcap"
        with open(dst, "wb") as g:
            w = Writer(g, chunk_size=4096, compression=CompressionType.NONE)
            w.start(profile=reader.get_header().profile, library="ndrisk scripts/fuzz_seeds.py")
            schema_ids, channel_ids, counts = {}, {}, {}
            for sid, s in summary.schemas.items():
                schema_ids[sid] = w.register_schema(s.name, s.encoding, s.data)
            for cid, c in summary.channels.items():
                channel_ids[cid] = w.register_channel(c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), c.metadata)
            for _schema, channel, message in reader.iter_messages():
                k = counts.get(channel.id, 0)
                if k >= n_per_channel:
                    continue
                counts[channel.id] = k + 1
                w.add_message(channel_ids[channel.id], message.log_time, message.data, message.publish_time, k)
            for m in reader.iter_metadata():
                w.add_metadata(m.name, m.metadata)
            w.finish()
        print(f"{dst}: {dst.stat().st_size} bytes, {sum(counts.values())} messages")
