"""Reads a rememnav MCAP recording as a user would: the official Python reader (`mcap`) with CRCs
checked, the Foxglove messages decoded with `mcap-protobuf-support` from the schemas in the file,
the `/decision` messages as JSON checked against their JSON Schema (`jsonschema`), every
compressed image parsed as a JPEG or PNG, and the transforms checked to form one tree rooted at
`world`.

Usage: read_mcap.py FILE. Prints one JSON object: per-topic message counts, the schema name and
encodings of each topic, the messages decoded, the images parsed, the frames of the transform
tree, the statistics' message count and the metadata names. Exits 3 when a module is missing (the
Rust test reports that as a skip unless it must not), 1 with a message when a check fails.
"""

import json
import struct
import sys

try:
    import jsonschema
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory
except ImportError as e:
    print(f"read_mcap.py: a python module is missing: {e}", file=sys.stderr)
    sys.exit(3)


def fail(message: str) -> None:
    print(f"read_mcap.py: {message}", file=sys.stderr)
    sys.exit(1)


def image_size(data: bytes, fmt: str) -> tuple:
    """(width, height) of a JPEG (its SOF marker) or a PNG (its IHDR), or a failure."""
    if fmt == "png":
        if data[:8] != b"\x89PNG\r\n\x1a\n" or data[12:16] != b"IHDR":
            fail("not a PNG")
        return struct.unpack(">II", data[16:24])
    if fmt != "jpeg" or data[:2] != b"\xff\xd8" or data[-2:] != b"\xff\xd9":
        fail(f"not a complete {fmt} image")
    i = 2
    while i + 4 <= len(data):
        if data[i] != 0xFF:
            fail(f"bad JPEG marker at {i}")
        marker = data[i + 1]
        length = struct.unpack(">H", data[i + 2:i + 4])[0]
        if marker in (0xC0, 0xC1, 0xC2):
            height, width = struct.unpack(">HH", data[i + 5:i + 9])
            return width, height
        i += 2 + length
    fail("a JPEG without a frame header")
    return (0, 0)


def main() -> None:
    counts, schemas, decoded, images = {}, {}, 0, 0
    parents = {}
    protobuf = DecoderFactory()
    with open(sys.argv[1], "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        for schema, channel, message in reader.iter_messages():
            topic = channel.topic
            counts[topic] = counts.get(topic, 0) + 1
            schemas[topic] = [schema.name, schema.encoding, channel.message_encoding]
            if channel.message_encoding == "json":
                value = json.loads(message.data)
                jsonschema.validate(value, json.loads(schema.data))
            else:
                decoder = protobuf.decoder_for(channel.message_encoding, schema)
                if decoder is None:
                    fail(f"{topic}: no decoder for {schema.name}")
                value = decoder(message.data)
                if schema.name == "foxglove.CompressedImage":
                    image_size(value.data, value.format)
                    images += 1
                if schema.name == "foxglove.FrameTransforms":
                    for t in value.transforms:
                        known = parents.setdefault(t.child_frame_id, t.parent_frame_id)
                        if known != t.parent_frame_id:
                            fail(f"{t.child_frame_id} has two parents")
                if schema.name == "foxglove.RawImage" and len(value.data) != value.step * value.height:
                    fail(f"{topic}: {len(value.data)} bytes for {value.step}×{value.height}")
            decoded += 1
        summary = reader.get_summary()
        metadata = sorted(m.name for m in reader.iter_metadata())
    # One tree: every frame reaches `world`, which has no parent.
    frames = set(parents) | set(parents.values())
    for frame in frames:
        seen, at = set(), frame
        while at != "world":
            if at in seen or at not in parents:
                fail(f"{frame} does not reach world")
            seen.add(at)
            at = parents[at]
    print(
        json.dumps(
            {
                "counts": counts,
                "schemas": schemas,
                "decoded": decoded,
                "images": images,
                "frames": sorted(frames),
                "statistics_message_count": summary.statistics.message_count,
                "metadata": metadata,
            },
            sort_keys=True,
        )
    )


if __name__ == "__main__":
    main()
