"""MCAP logs -> columns: ``open_log(path)`` gives a :class:`Log`.

Layers, each one concern (see each module's docstring):

- :mod:`~analysis.ingest.scanner`: finds every readable message, even in a truncated or
  corrupted file (summary when intact, linear scan with resynchronisation otherwise).
- :mod:`~analysis.ingest.ros2msg` and :mod:`~analysis.ingest.cdr`: ROS 2 definitions and
  the CDR decoders (a numpy structured-dtype fast path for fixed-size types, a compiled
  decoder for the rest).
- :mod:`~analysis.ingest.decoders`: the registry of channel decoders per encoding
  (ROS 2 CDR, JSON, protobuf); :mod:`~analysis.ingest.rows` turns rows into columns.
- :mod:`~analysis.ingest.cache`: the content-keyed Parquet cache.
- :mod:`~analysis.ingest.log`: the :class:`Log` that composes them;
  :mod:`~analysis.ingest.info`: ``checkin info``.
"""
from __future__ import annotations

from analysis.ingest.errors import DamageWarning, IngestError
from analysis.ingest.log import Attachment, ChannelInfo, Log, LogError, open_log
from analysis.ingest.scanner import Damage

__all__ = ["Attachment", "ChannelInfo", "Damage", "DamageWarning", "IngestError", "Log", "LogError", "open_log"]
