"""Random damage never escapes as a traceback: only IngestError or a log that says what it lost."""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from analysis.ingest import DamageWarning, open_log
from analysis.ingest.errors import IngestError


def _try(path: Path) -> int:
    """Messages recovered from /counter (0 when the file is rejected with an IngestError)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DamageWarning)
        try:
            log = open_log(path, cache_dir=False)
            idx = log.arrays("/counter")["index"] if "/counter" in log.topics else np.zeros(0)
        except IngestError:
            return 0
    # whatever was recovered is genuine: indices are distinct message numbers of the writer
    assert len(np.unique(idx)) == len(idx) and (idx < 2000).all()
    return len(idx)


def _mutations(data: bytes, rng: np.random.Generator, count: int):
    for _ in range(count):
        d = bytearray(data)
        kind = rng.integers(3)
        if kind == 0:
            for _ in range(int(rng.integers(1, 4))):
                d[int(rng.integers(len(d)))] ^= int(rng.integers(1, 256))
        elif kind == 1:
            d = d[: int(rng.integers(8, len(d)))]
        else:
            a = int(rng.integers(8, len(d) - 16))
            d[a:a + 16] = rng.bytes(16)
        yield bytes(d)


def _run(tmp_path: Path, make_log, seed: int, count: int) -> None:
    src = make_log("src.mcap", n=2000).read_bytes()
    rng = np.random.default_rng(seed)
    p = tmp_path / "m.mcap"
    for data in _mutations(src, rng, count):
        p.write_bytes(data)
        _try(p)


def test_random_damage_quick(tmp_path: Path, make_log) -> None:
    _run(tmp_path, make_log, seed=1, count=40)


@pytest.mark.heavy
def test_random_damage_sweep(tmp_path: Path, make_log) -> None:
    _run(tmp_path, make_log, seed=2, count=1500)
