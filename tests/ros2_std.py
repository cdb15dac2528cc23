"""A writer of small MCAPs with mcap-ros2-support and the standard ROS 2 message definitions
(those the pick-and-place example logs, :mod:`analysis.demo.pickplace.msgs`), for tests that
check the check-in on logs a ROS 2 robot writes; and a record-by-record log copier."""
from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from mcap_ros2.writer import Writer as Ros2Writer

from analysis.demo.pickplace.msgs import schema_text

#: MCAP schema name -> the ros2msg text, the standard ROS 2 definitions (as rosbag2 records them)
DEFINITIONS: dict[str, str] = {name: schema_text(name.replace("/msg/", "/")) for name in (
    "sensor_msgs/msg/JointState", "geometry_msgs/msg/PoseStamped", "std_msgs/msg/String", "std_msgs/msg/Float64")}


def stamp(t_ns: int) -> dict[str, int]:
    return {"sec": t_ns // 1_000_000_000, "nanosec": t_ns % 1_000_000_000}


def write_log(path: Path, topics: dict[str, str], messages: Iterable[tuple[str, int, dict[str, Any]]],
              metadata: dict[str, dict[str, str]] | None = None, chunk_size: int = 1 << 20,
              metadata_first: bool = False) -> Path:
    """``messages``: (topic, log time in ns, message dict) in any order; ``topics``: topic -> type.
    ``metadata_first``: the metadata records before the messages (a cut log keeps them)."""
    with open(path, "wb") as fh:
        w = Ros2Writer(fh, chunk_size=chunk_size)
        if metadata_first:
            for name, data in (metadata or {}).items():
                w._writer.add_metadata(name, data)
        schemas = {t: w.register_msgdef(kind, DEFINITIONS[kind]) for t, kind in topics.items()}
        for topic, t_ns, msg in messages:
            w.write_message(topic, schemas[topic], msg, log_time=t_ns, publish_time=t_ns)
        if not metadata_first:
            for name, data in (metadata or {}).items():
                w._writer.add_metadata(name, data)
        w.finish()
    return path


def copy_log(src: Path, dst: Path, metadata: Any = None) -> Path:
    """Copy an MCAP log record by record (mcap Reader -> Writer); ``metadata(name, values)``
    returns the values to write for each metadata record, or None to drop it."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f, open(dst, "wb") as out:
        reader = make_reader(f)
        header = reader.get_header()
        writer = Writer(out)
        writer.start(profile=header.profile, library=header.library)
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding,
                                                               schemas[schema.id], dict(channel.metadata))
            writer.add_message(channels[channel.id], log_time=msg.log_time, data=msg.data,
                               publish_time=msg.publish_time, sequence=msg.sequence)
        for meta in reader.iter_metadata():
            values = dict(meta.metadata) if metadata is None else metadata(meta.name, dict(meta.metadata))
            if values is not None:
                writer.add_metadata(meta.name, values)
        for att in reader.iter_attachments():
            writer.add_attachment(att.create_time, att.log_time, att.name, att.media_type, att.data)
        writer.finish()
    return dst


def decoded(path: Path) -> dict[str, list[tuple[int, Any]]]:
    """Every message of a log decoded by mcap-ros2-support (the independent reference), per
    topic: (log time, message) in file order."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list[tuple[int, Any]]] = {}
    with open(path, "rb") as fh:
        for _, channel, message, ros in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            out.setdefault(channel.topic, []).append((message.log_time, ros))
    return out
