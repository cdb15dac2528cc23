"""Writers of small MCAP logs with known contents, for the ingest tests.

Logs are written with the ``mcap`` / ``mcap-ros2-support`` writers (independent of our
reader); values come from seeded generators so every test can compare against its inputs.
"""
from __future__ import annotations

import struct
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace

import pytest
from mcap.writer import CompressionType, Writer

REPO = Path(__file__).resolve().parents[2]
MSG_DIR = REPO / "analysis" / "demo" / "msgs" / "breve_msgs" / "msg"
TIME_DEF = "int32 sec\nuint32 nanosec\n"
SEP = "=" * 80


def demo_schema(name: str) -> str:
    """A demo .msg as a rosbag2 writer would store it (with its Time dependency)."""
    text = (MSG_DIR / f"{name}.msg").read_text()
    return f"{text}\n{SEP}\nMSG: builtin_interfaces/Time\n{TIME_DEF}"


#: A flat fixed-size message: stamp + 2 scalars (used by the damage and cache tests)
COUNTER_DEF = "builtin_interfaces/Time stamp\nuint32 index\nfloat64 value\n" + f"{SEP}\nMSG: builtin_interfaces/Time\n{TIME_DEF}"


def counter_payload(i: int) -> bytes:
    """CDR of COUNTER_DEF for message ``i``: value = i * 0.5 (hand-laid: header, 4+4, 4, pad 4, 8)."""
    return b"\x00\x01\x00\x00" + struct.pack("<iII4xd", i // 1000, (i % 1000) * 1_000_000, i, i * 0.5)


def write_counter_log(path: Path, n: int = 2000, chunk_size: int = 4096, compression: CompressionType = CompressionType.ZSTD,
                      extra_topic: bool = True) -> Path:
    """``n`` counter messages at 1 kHz on /counter (and every 10th on /slow), small chunks."""
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=chunk_size, compression=compression)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("test_msgs/msg/Counter", "ros2msg", COUNTER_DEF.encode())
        c1 = w.register_channel("/counter", "cdr", sid)
        c2 = w.register_channel("/slow", "cdr", sid) if extra_topic else None
        for i in range(n):
            t = 1_000_000_000 + i * 1_000_000
            w.add_message(c1, log_time=t, data=counter_payload(i), publish_time=t, sequence=i)
            if c2 is not None and i % 10 == 0:
                w.add_message(c2, log_time=t, data=counter_payload(i), publish_time=t, sequence=i)
        w.add_metadata("breve_run", {"run_id": "r1", "targeting": "on"})
        w.add_attachment(create_time=1, log_time=2, name="config.yaml", media_type="application/yaml", data=b"a: 1\n")
        w.finish()
    return path


@pytest.fixture
def counter_log(tmp_path: Path) -> Path:
    return write_counter_log(tmp_path / "counter.mcap")


@pytest.fixture
def make_log(tmp_path: Path) -> Callable[..., Path]:
    def make(name: str = "c.mcap", **kw: object) -> Path:
        return write_counter_log(tmp_path / name, **kw)  # type: ignore[arg-type]
    return make


@pytest.fixture
def helpers() -> SimpleNamespace:
    """The writers above, for tests that need them directly (no package import of tests/)."""
    return SimpleNamespace(
        COUNTER_DEF=COUNTER_DEF, counter_payload=counter_payload, write_counter_log=write_counter_log,
        demo_schema=demo_schema, SEP=SEP, TIME_DEF=TIME_DEF,
    )
