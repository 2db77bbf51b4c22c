"""Reads a rememnav MCAP recording with the official Python reader (mcap==1.6.0), checking CRCs.

Usage: read_mcap.py FILE. Prints one JSON object: per-topic message counts, the schema name and
encoding of each topic, the statistics' message count, the metadata names. Exits 3 when the
`mcap` module is not installed (the Rust test reports that as a skip unless it must not).
"""

import json
import sys

try:
    from mcap.reader import make_reader
except ImportError:
    print("read_mcap.py: the python 'mcap' module is not installed", file=sys.stderr)
    sys.exit(3)


def main() -> None:
    counts = {}
    schemas = {}
    with open(sys.argv[1], "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        for schema, channel, message in reader.iter_messages():
            json.loads(message.data)  # every message is JSON
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            schemas[channel.topic] = [schema.name, schema.encoding, channel.message_encoding]
        summary = reader.get_summary()
        metadata = sorted(m.name for m in reader.iter_metadata())
    print(
        json.dumps(
            {
                "counts": counts,
                "schemas": schemas,
                "statistics_message_count": summary.statistics.message_count,
                "metadata": metadata,
            },
            sort_keys=True,
        )
    )


if __name__ == "__main__":
    main()
