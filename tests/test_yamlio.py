"""yamlio: line numbers, bounded loading, schema errors that name file, line and key path."""
from __future__ import annotations

import pytest

from analysis.yamlio import Field, YamlError, check_fields, load_yaml, parse_yaml


def test_lines_and_key_paths() -> None:
    doc = parse_yaml(b"a:\n  b: 1\n  c: [1, 2]\nlist:\n  - x: 1\n  - x: 2\n", "t.yaml")
    assert doc.data == {"a": {"b": 1, "c": [1, 2]}, "list": [{"x": 1}, {"x": 2}]}
    assert doc.line(("a", "b")) == 2
    assert doc.line(("list", 1, "x")) == 6
    assert doc.line(("a", "nope")) == 1  # falls back to the nearest ancestor
    assert str(doc.error(("list", 1, "x"), "bad")) == "t.yaml:6: list[1].x: bad"


def test_unknown_key_suggests_nearest() -> None:
    doc = parse_yaml(b"metrics:\n  reducr: p99\n", "t.yaml")
    with pytest.raises(YamlError, match=r"t\.yaml:2: metrics\.reducr: unknown key 'reducr' \(did you mean 'reducer'\?\)"):
        check_fields(doc, ("metrics",), doc.data["metrics"], {"reducer": Field(str), "signal": Field(str)})


def test_types_required_choices() -> None:
    doc = parse_yaml(b"m:\n  floor: true\n  how: lin\n", "t.yaml")
    m = doc.data["m"]
    with pytest.raises(YamlError, match=r"t\.yaml:2: m\.floor: expected a number, got true \(a boolean\)"):
        check_fields(doc, ("m",), m, {"floor": Field(float), "how": Field(str)})
    with pytest.raises(YamlError, match=r"m\.how: 'lin' is not one of previous, nearest, linear \(did you mean 'linear'\?\)"):
        check_fields(doc, ("m",), m, {"floor": Field(bool), "how": Field(str, choices=("previous", "nearest", "linear"))})
    with pytest.raises(YamlError, match=r"t\.yaml:1: m: missing required key 'signal'"):
        check_fields(doc, ("m",), m, {"floor": Field(bool), "how": Field(str), "signal": Field(str, required=True)})
    out = check_fields(doc, ("m",), m, {"floor": Field(bool), "how": Field(str), "tol": Field(float, default=0.5)})
    assert out == {"floor": True, "how": "lin", "tol": 0.5}


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        (b"a: 1\na: 2\n", r"b\.yaml:1: a: duplicate key \(line 2\)"),
        (b"a: [1\n", r"b\.yaml:2: invalid YAML"),
        (b"a: \xff\n", r"b\.yaml:1: not UTF-8 \(byte 0xff at offset 3\)"),
        (b"", r"b\.yaml: empty YAML document"),
        (b"a: 1\n---\nb: 2\n", r"b\.yaml:\d+: invalid YAML"),
    ],
)
def test_bad_yaml_is_one_clear_error(raw: bytes, message: str) -> None:
    with pytest.raises(YamlError, match=message):
        parse_yaml(raw, "b.yaml")


def test_yaml_bomb_is_bounded() -> None:
    rows = ["a: &a [x, x, x, x, x, x, x, x, x]"]
    for prev, name in zip("abcdefgh", "bcdefghi", strict=True):
        rows.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 9) + "]")
    with pytest.raises(YamlError, match=r"expands to more than 200000 nodes"):
        parse_yaml("\n".join(rows).encode(), "bomb.yaml")


def test_aliases_and_merge_keys_expand() -> None:
    doc = parse_yaml(b"base: &b {floor: 0.05, damping: 0.001}\nv: {<<: *b, floor: 0.02}\n", "t.yaml")
    assert doc.data["v"] == {"floor": 0.02, "damping": 0.001}


def test_missing_and_oversize_files(tmp_path) -> None:
    with pytest.raises(YamlError, match=r"nope\.yaml: cannot read"):
        load_yaml(tmp_path / "nope.yaml")
    big = tmp_path / "big.yaml"
    big.write_bytes(b"a: 1\n" * 300_000)
    with pytest.raises(YamlError, match=r"big\.yaml: larger than"):
        load_yaml(big)
