"""breve-checkin: turn a controller's nightly MCAP logs into a check-in.

The public entry points are small: :func:`open_log` reads a log into columns; the
Orchestrator (:mod:`analysis.checkin`) runs a check-in template over many logs.
"""
from __future__ import annotations

__version__ = "0.1.0"

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from analysis.ingest import Log


def open_log(path, **kwargs) -> "Log":
    """Open an MCAP log for reading columns. See :func:`analysis.ingest.open_log`."""
    from analysis.ingest import open_log as _open_log

    return _open_log(path, **kwargs)


__all__ = ["__version__", "open_log"]
