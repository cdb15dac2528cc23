"""Bounds on what one log may make the ingest allocate or do.

Every length, size and count read from a file is checked against these before it is used,
so a small hostile file (a decompression bomb, a length prefix of 2**31, a schema whose
nested types fan out) costs bounded memory and time. A log that exceeds a bound is not an
error: the chunk, record or channel that exceeds it is refused as damage (or, for a schema,
the channel does not decode) with a reason naming the bound, and the rest is read.

The defaults fit this project's machines (a worker peaks well under 1 GiB on any single
chunk) and are far above what recorders write (mcap and rosbag2 write chunks of 1-4 MiB;
a single large message gets a chunk of its own). Pass ``open_log(..., limits=Limits(...))``
to read logs that need more.
"""
from __future__ import annotations

from dataclasses import dataclass

MIB = 1 << 20


@dataclass(frozen=True)
class Limits:
    """The ingest's bounds (see the module docstring); every field is configurable.

    Attributes:
        max_chunk_bytes: largest uncompressed size of one chunk (its records). A chunk that
            declares more, or inflates past what it declares, is refused (damage ``chunk``)
            without being decompressed further. Its compressed size may exceed this by the
            codec's worst-case expansion (1/8 + 64 KiB). Also the largest run of messages
            outside chunks read at once.
        max_record_bytes: largest record read whole outside a chunk. A Schema, Channel,
            Metadata or Attachment record above it is skipped as damage (kind ``limit``);
            MessageIndex records above it are not used (their chunk is parsed instead); a
            summary section above it is not read (the file is read record by record).
        max_schema_fields: largest number of fields a message type may expand to (nested
            types counted once per place they appear, fixed arrays of messages once per
            element). A ``ros2msg`` schema above it, or JSON messages with more distinct
            keys, make that channel refuse to decode with one line; other channels decode.
        max_decoders: most decoders built for one file (one per distinct schema and message
            encoding, built only for the channels asked for). A file of tens of thousands of
            schemas would otherwise cost a compiled decoder each; past the bound a channel
            refuses to decode with one line naming it, the channels decoded so far keep theirs.
        max_decoder_fields: most fields the decoders of one file expand to together (each
            ``ros2msg`` decoder counts its fields, others count 1); past it, as ``max_decoders``.
    """

    max_chunk_bytes: int = 128 * MIB
    max_record_bytes: int = 128 * MIB
    max_schema_fields: int = 10_000
    max_decoders: int = 4096
    max_decoder_fields: int = 200_000

    def __post_init__(self) -> None:
        for name in ("max_chunk_bytes", "max_record_bytes", "max_schema_fields", "max_decoders", "max_decoder_fields"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"Limits.{name} must be a positive int, not {value!r}")

    @property
    def max_compressed_chunk_bytes(self) -> int:
        """Largest compressed size accepted for a chunk (incompressible data grows a little)."""
        return self.max_chunk_bytes + self.max_chunk_bytes // 8 + 64 * 1024


DEFAULT_LIMITS = Limits()
