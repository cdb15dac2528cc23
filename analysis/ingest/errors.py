"""The ingest stage's user-facing error and its damage warning.

Every problem the ingest can meet in a log (a missing or non-MCAP file, an encoding it
cannot decode, an unknown field) is an :class:`IngestError` whose message names the file and
what is wrong. Damage that was *recovered from* (a truncated tail, a chunk with a bad CRC) is
not an error: it is listed in ``Log.damage`` and announced once per file as a
:class:`DamageWarning` through the :mod:`warnings` module.
"""
from __future__ import annotations

from analysis.errors import CheckinError


class IngestError(CheckinError):
    """A log cannot be read as asked: the message names the file, the topic and the reason."""


class DamageWarning(UserWarning):
    """A log was damaged; what could be recovered was, and ``Log.damage`` says what was lost."""
