"""What the logs hold, read for the starter within a bound: every channel's timing from the
files' indexes (nothing decoded), the metadata records, and the columns of the most relevant
topics, each decoded once, in the first log that holds it, all of a log's in one pass.

A log of 65,535 channels costs its structure and one timing per channel (linear in the channel
count); only :data:`MAX_DECODED` topics are decoded, chosen from the index alone: topics a
template can name, not infrastructure (TF, rosout, parameter events), not image or point-cloud
blobs, spanning most of their log, steady, with many messages. The others are listed as left out.
"""
from __future__ import annotations

import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from analysis.checkin.alignment import is_latched
from analysis.checkin.starter.candidates import TopicCandidates, candidates
from analysis.checkin.starter.facts import TopicFacts
from analysis.errors import CheckinError
from analysis.ingest import Log, open_log
from analysis.ingest.timing import timing

#: at most this many topics are decoded for the starter (the most relevant first)
MAX_DECODED = 48
#: at most this many distinct values of one metadata key are kept
MAX_META_VALUES = 64


@dataclass
class Survey:
    """What :func:`survey` found."""

    logs: list[Path] = field(default_factory=list)
    unreadable: list[str] = field(default_factory=list)
    metadata: dict[str, dict[str, list[str]]] = field(default_factory=dict)
    topics: dict[str, TopicFacts] = field(default_factory=dict)
    candidates: dict[str, TopicCandidates] = field(default_factory=dict)
    undecodable: dict[str, str] = field(default_factory=dict)
    left_out: list[TopicFacts] = field(default_factory=list)

    def decoded(self) -> list[TopicFacts]:
        """The decoded topics, the most relevant first."""
        return sorted((self.topics[t] for t in self.candidates), key=lambda f: f.relevance(), reverse=True)


def _log_span(log: Log) -> int:
    firsts = [c.first_ns for c in log.channels if c.count > 1 and c.first_ns is not None]
    lasts = [c.last_ns for c in log.channels if c.count > 1 and c.last_ns is not None]
    return (max(lasts) - min(firsts)) if firsts and lasts else 0


def _opened(paths: Sequence[Path], found: Survey) -> Iterator[Log]:
    for path in paths:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # damage: the run says it; the starter reads what decodes
            try:
                yield open_log(path, cache_dir=False)
            except CheckinError as err:
                found.unreadable.append(str(err))


def survey(paths: Sequence[Path]) -> Survey:
    """Read ``paths`` for the starter (see the module docstring)."""
    found = Survey()
    opened: list[Log] = []
    for log in _opened(paths, found):
        found.logs.append(log.path)
        opened.append(log)
        for name, record in log.metadata.items():
            keys = found.metadata.setdefault(name, {})
            for k, v in record.items():
                seen = keys.setdefault(k, [])
                if v not in seen and len(seen) < MAX_META_VALUES:
                    seen.append(v)
        span = _log_span(log)
        for c in log.channels:
            if c.count == 0 or c.topic in found.topics:
                continue
            try:
                times = log.log_times(c.topic) if len(log.channel_ids(c.topic)) > 1 else log.channel_log_times(c.id)
            except CheckinError as err:  # channels of one topic with different types
                found.undecodable.setdefault(c.topic, str(err))
                continue
            found.topics[c.topic] = TopicFacts(c.topic, c.schema_name, c.message_encoding, timing(times), log.path, span,
                                               is_latched(c.metadata))
    ranked = sorted(found.topics.values(), key=lambda f: f.relevance(), reverse=True)
    chosen = [f for f in ranked if f.nameable and not f.blob][:MAX_DECODED]
    found.left_out = [f for f in ranked if f not in chosen]
    for log in opened:
        mine = [f for f in chosen if f.log == log.path]
        if not mine:
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            got = log.read_each([f.topic for f in mine])
        for facts in mine:
            cols = got[facts.topic]
            if isinstance(cols, CheckinError):
                found.undecodable[facts.topic] = str(cols)
                continue
            found.candidates[facts.topic] = candidates(facts, cols)
    return found
