"""Names a template or claims file uses, checked against what the logs hold.

The schemas check a template against itself; what a name means is only in the logs: a variant
a claim is about, the regime value it will fly in. :func:`check_claim_names` checks a claim's
candidate, incumbent and regime values against the runs' metadata (the runs of the logs about
to be checked in, or of a check-in being adjudicated) and says, at the claim's line, the
nearest names there are. :func:`claims_doc` finds those lines: the claims inline in a template
or in a claims file.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from analysis.schema.claims import ClaimSpec
from analysis.schema.common import TemplateError, fail, one_line
from analysis.yamlio import Path_, YamlDoc, YamlError, load_yaml, suggest

#: Most names a "did you mean / names are" hint lists.
SHOWN = 12


def hint(name: str, have: Iterable[str], what: str) -> str:
    """`` (did you mean 'x'?); <what>: a, b, c``: the nearest of ``have`` and what there is."""
    have = sorted(set(have))
    shown = ", ".join(have[:SHOWN]) + (f" and {len(have) - SHOWN} more" if len(have) > SHOWN else "")
    return f"{suggest(name, have)}; {what}: {shown or 'none'}"


def claims_doc(path: str | Path) -> tuple[YamlDoc, Path_]:
    """A claims file's document and the key path of its list of claims (a bare list, or a
    mapping with ``claims:``), for errors at a claim's lines.

    Raises:
        TemplateError: the file cannot be read.
    """
    try:
        doc = load_yaml(path)
    except YamlError as err:
        raise TemplateError(one_line(str(err))) from None
    return doc, (() if isinstance(doc.data, list) else ("claims",))


def _norm(value: str) -> str:
    """A regime value as claims compare it (``On`` is ``on``)."""
    return str(value).strip().lower()


def check_claim_names(claims: Sequence[ClaimSpec], doc: YamlDoc, base: Path_,
                      runs: Iterable[tuple[str, Mapping[str, str]]], *, what: str) -> None:
    """Every variant and regime value a claim names is one that ``runs`` have.

    Args:
        claims: the claims, in the order they are written under ``base`` in ``doc``.
        doc, base: where the claims are written (:func:`claims_doc`, or a template's document
            and ``("claims",)``), for the error's line.
        runs: ``(variant, regime)`` of every run (a failed run's variant counts: it was flown).
        what: the runs, in words (``the 9 runs``, ``check-in checkin_PM0130``).

    Raises:
        TemplateError: at the claim's ``candidate``, ``incumbent`` or ``regime.<key>`` line,
            with the nearest names.
    """
    variants: set[str] = set()
    regimes: dict[str, set[str]] = {}
    for variant, regime in runs:
        variants.add(variant)
        for key, value in regime.items():
            regimes.setdefault(key, set()).add(_norm(value))
    if not variants:
        return
    raw = doc.data if not base else doc.data.get(base[0]) if isinstance(doc.data, dict) else None
    for i, claim in enumerate(claims):
        at: Path_ = base + (i,)
        written = raw[i] if isinstance(raw, list) and i < len(raw) and isinstance(raw[i], dict) else {}
        for key, variant in (("candidate", claim.candidate), ("incumbent", claim.incumbent)):
            if variant not in variants and (key == "candidate" or "incumbent" in written):
                raise fail(doc, at + (key,), f"claim '{claim.id}': variant '{variant}' is the variant of none of "
                           f"{what}{hint(variant, variants, 'variants')}")
        for key, value in claim.regime.items():
            have = regimes.get(key, set())
            if _norm(value) not in have:
                raise fail(doc, at + ("regime", key), f"claim '{claim.id}': no run of {what} has {key} "
                           f"'{value}'{hint(_norm(value), have, f'{key} values')}")
