"""The one base exception the CLI turns into a clear one-line error.

Every stage raises its own subclass (``IngestError``, ``TemplateError``, ...) with a
message a user can act on: it names the file and what is wrong. Anything that is not a
``CheckinError`` reaching the CLI is a bug in this tool.
"""
from __future__ import annotations


class CheckinError(Exception):
    """A user-facing error: bad input, a missing file, a failed gate of the environment."""
