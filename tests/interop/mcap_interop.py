"""MCAP interoperability with Python's `mcap` package (an independent
implementation): read what srtr writes, and write what SPEC 5 describes for
srtr to read.

    python3 tests/interop/mcap_interop.py read FILE.mcap EXPECTED_COUNT
    python3 tests/interop/mcap_interop.py write IN.jsonl OUT.mcap [TOPIC]

Run by tests/mcap_interop.rs; scripts/test installs the package.
"""

import json
import sys

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer


def read(path, expected):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, "no summary section"
        channels = list(summary.channels.values())
        assert len(channels) == 1, channels
        channel = channels[0]
        assert channel.topic == "/srtr/trace", channel.topic
        assert channel.message_encoding == "json", channel.message_encoding
        schema = summary.schemas[channel.schema_id]
        assert schema.encoding == "jsonschema", schema.encoding
        json.loads(schema.data)
        count = 0
        last_t = -1
        for _, _, message in reader.iter_messages(topics=["/srtr/trace"]):
            element = json.loads(message.data)
            assert element["t"] > last_t, (element["t"], last_t)
            last_t = element["t"]
            stamp = element.get("stamp")
            expected_time = round(stamp * 1e9) if stamp is not None else element["t"]
            assert message.log_time == expected_time, (message.log_time, expected_time)
            count += 1
        assert count == int(expected), (count, expected)
    print(f"ok: {count} messages")


def write(source, target, topic="/srtr/trace"):
    with open(source) as f:
        elements = [json.loads(line) for line in f if line.strip()]
    with open(target, "wb") as out:
        writer = Writer(out, compression=CompressionType.ZSTD, chunk_size=512)
        writer.start(profile="", library="python-mcap-interop")
        schema = writer.register_schema(
            name="srtr.TraceElement",
            encoding="jsonschema",
            data=json.dumps({"type": "object"}).encode(),
        )
        channel = writer.register_channel(
            topic=topic, message_encoding="json", schema_id=schema
        )
        for element in elements:
            stamp = element.get("stamp")
            time = round(stamp * 1e9) if stamp is not None else element["t"]
            writer.add_message(
                channel_id=channel,
                log_time=time,
                publish_time=time,
                data=json.dumps(element).encode(),
            )
        writer.finish()
    print(f"ok: wrote {len(elements)} messages")


if __name__ == "__main__":
    command, *args = sys.argv[1:]
    {"read": read, "write": write}[command](*args)
