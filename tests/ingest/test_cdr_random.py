"""Random message definitions: our decoders against the values mcap-ros2-support serialized.

Each seed draws a definition (every primitive, fixed arrays, bounded and unbounded sequences,
strings, nested messages, arrays and sequences of nested messages, in random order so every
alignment case comes up), random messages of it, writes them with mcap-ros2-support's writer
and compares every column with the inputs. Fixed-size draws go through the structured-dtype
path, the others through the compiled general path.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.writer import Writer as Ros2Writer

from analysis.ingest import open_log
from analysis.ingest.ros2msg import is_fixed, parse_schema

PRIMS = ["bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "float32", "float64"]
SEP = "=" * 80


def _draw_def(rng: np.random.Generator, name: str, depth: int, subs: dict[str, str], fixed_only: bool) -> str:
    lines = []
    for i in range(int(rng.integers(1, 7))):
        kind = rng.choice(["prim", "prim", "arr", "seq", "bseq", "str", "nested", "nested_arr", "nested_seq"])
        if fixed_only and kind in ("seq", "bseq", "str", "nested_seq"):
            kind = "prim"
        if depth >= 2 and kind.startswith("nested"):
            kind = "prim"
        t = str(rng.choice(PRIMS))
        if kind == "prim":
            lines.append(f"{t} f{i}")
        elif kind == "arr":
            lines.append(f"{t}[{int(rng.integers(1, 5))}] f{i}")
        elif kind == "seq":
            lines.append(f"{t}[] f{i}")
        elif kind == "bseq":
            lines.append(f"{t}[<={int(rng.integers(1, 4))}] f{i}")
        elif kind == "str":
            lines.append(f"string f{i}" if rng.random() < 0.7 else f"string[{int(rng.integers(1, 3))}] f{i}")
        else:
            sub = f"{name}S{i}"
            subs[sub] = _draw_def(rng, sub, depth + 1, subs, fixed_only)
            suffix = {"nested": "", "nested_arr": f"[{int(rng.integers(1, 4))}]", "nested_seq": "[]"}[kind]
            lines.append(f"test_msgs/{sub}{suffix} f{i}")
    return "\n".join(lines) + "\n"


def _value(t: str, rng: np.random.Generator):
    if t == "bool":
        return bool(rng.integers(2))
    if t in ("byte", "char"):  # uint8 in ROS 2; mcap-ros2-support writes them as int8: stay in 0..127
        return int(rng.integers(0, 128))
    if t == "uint8":
        return int(rng.integers(0, 256))
    if t == "float32":
        return float(np.float32(rng.normal()))
    if t == "float64":
        return float(rng.normal())
    bits = int(t.lstrip("uint"))
    if t.startswith("u"):
        return int(rng.integers(0, 2 ** min(bits, 63)))
    return int(rng.integers(-(2 ** (min(bits, 63) - 1)), 2 ** (min(bits, 63) - 1)))


def _msg(defs, typ: str, rng: np.random.Generator) -> dict:
    out = {}
    for f in defs[typ].fields:
        def one(f=f):
            if f.type == "string":
                return "".join(rng.choice(list("abc_xyz"), int(rng.integers(0, 6))))
            if f.type in defs:
                return _msg(defs, f.type, rng)
            return _value(f.type, rng)
        if f.array is None:
            out[f.name] = one()
        else:
            n = f.array if f.array >= 0 else int(rng.integers(0, (f.bound if f.bound else 4) + 1))
            vals = [one() for _ in range(n)]
            out[f.name] = bytes(vals) if f.type in ("uint8", "byte") and f.type not in defs else vals
    return out


def _leaf_values(defs, typ: str, msg: dict, prefix: str = "") -> dict[str, object]:
    """Expected column values of one message, in the ingest's naming."""
    out: dict[str, object] = {}
    for f in defs[typ].fields:
        key, v = prefix + f.name, msg[f.name]
        if f.type in defs and f.array is None:
            out.update(_leaf_values(defs, f.type, v, key + "."))
        elif f.type in defs:
            subkeys = _leaf_keys(defs, f.type)
            elems = [_leaf_values(defs, f.type, e) for e in v]
            for sk in subkeys:
                out[f"{key}.{sk}"] = [e[sk] for e in elems]
        else:
            out[key] = list(v) if isinstance(v, (bytes, list)) else v
    return out


def _leaf_keys(defs, typ: str, prefix: str = "") -> list[str]:
    keys = []
    for f in defs[typ].fields:
        if f.type in defs:
            keys += _leaf_keys(defs, f.type, prefix + f.name + ".")
        else:
            keys.append(prefix + f.name)
    return keys


def _norm(x):
    if isinstance(x, np.ndarray):
        return [_norm(y) for y in x.tolist()] if x.dtype == object else x.tolist()
    if isinstance(x, (list, tuple)):
        return [_norm(y) for y in x]
    if isinstance(x, (np.generic,)):
        return x.item()
    return x


def _check(seed: int, tmp_path: Path, fixed_only: bool) -> None:
    rng = np.random.default_rng(seed)
    subs: dict[str, str] = {}
    main = _draw_def(rng, "R", 0, subs, fixed_only)
    text = main + "".join(f"{SEP}\nMSG: test_msgs/{k}\n{v}" for k, v in subs.items())
    defs = parse_schema("test_msgs/msg/R", text)
    assert is_fixed(defs, "test_msgs/R") or not fixed_only
    msgs = [_msg(defs, "test_msgs/R", rng) for _ in range(int(rng.integers(1, 40)))]
    p = tmp_path / f"r{seed}.mcap"
    with open(p, "wb") as fh:
        w = Ros2Writer(fh, chunk_size=512)
        schema = w.register_msgdef("test_msgs/msg/R", text)
        for i, m in enumerate(msgs):
            w.write_message("/r", schema, m, log_time=i, publish_time=i)
        w.finish()
    log = open_log(p, cache_dir=False)
    assert log.decoder("/r").fast == is_fixed(defs, "test_msgs/R")
    cols = log.arrays("/r")
    for i, m in enumerate(msgs):
        want = _leaf_values(defs, "test_msgs/R", m)
        for k, v in want.items():
            got = _norm(cols[k][i])
            if isinstance(v, float) or (isinstance(v, list) and v and isinstance(v[0], float)):
                np.testing.assert_allclose(np.asarray(got, float), np.asarray(v, float), rtol=1e-6, err_msg=f"seed {seed} {k}\n{text}")
            else:
                assert got == _norm(v), f"seed {seed} row {i} {k}: {got!r} != {v!r}\n{text}"


@pytest.mark.parametrize("seed", range(12))
def test_random_definitions(seed: int, tmp_path: Path) -> None:
    _check(seed, tmp_path, fixed_only=False)


@pytest.mark.parametrize("seed", range(100, 108))
def test_random_fixed_definitions(seed: int, tmp_path: Path) -> None:
    _check(seed, tmp_path, fixed_only=True)


@pytest.mark.heavy
def test_random_definitions_sweep(tmp_path: Path) -> None:
    for seed in range(1000, 1400):
        _check(seed, tmp_path, fixed_only=bool(seed % 2))
