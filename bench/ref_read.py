"""The reference reader for ``bench_info.py``: mcap's own reader reads every message of a file and
decodes it (mcap-ros2-support for CDR, ``json.loads`` for JSON), the work ``checkin info`` does
(every channel decoded); prints the messages decoded per topic.

Usage: python bench/ref_read.py FILE.mcap
"""
from __future__ import annotations

import json
import sys
from collections import Counter

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main(path: str) -> None:
    factory = DecoderFactory()
    decoders: dict[int, object] = {}
    counts: Counter[str] = Counter()
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding == "json":
                json.loads(message.data)
            else:
                if channel.id not in decoders:
                    decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
                decoders[channel.id](message.data)  # type: ignore[operator]
            counts[channel.topic] += 1
    print(json.dumps({"topics": len(counts), "messages": sum(counts.values())}))


if __name__ == "__main__":
    main(sys.argv[1])
