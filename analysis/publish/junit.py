"""Claims as JUnit XML (``--junit FILE``): what CI systems show as test results.

Each claim is a test case of one suite (the check-in's experiment): a REJECT is a failure
(its deciding reason the message, every reason and lens in the text), an INCONCLUSIVE is
skipped with its reason, an ACCEPT passes. The file follows both the Jenkins xUnit plugin's
JUnit schema and the stricter Apache Ant one (a ``testsuites`` root, every required attribute,
``properties`` first and ``system-out`` / ``system-err`` last); tests/publish validates it
against both. Characters XML cannot hold (most control characters) show as their escapes (``\\x01``, :func:`analysis.publish.html.visible`).
"""
from __future__ import annotations

import socket
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path

from analysis.contract.folder import Checkin
from analysis.contract.records import Verdict
from analysis.fsutil import atomic_write_bytes
from analysis.provenance import tool_version
from analysis.publish.html import visible

#: verdict -> the JUnit element it becomes (None: a passed test case)
OUTCOME = {"REJECT": "failure", "INCONCLUSIVE": "skipped", "ACCEPT": None}


def _text(value: object) -> str:
    return visible(value, prose=True)


def _details(v: Verdict) -> str:
    lines = [f"{v.verdict}: {v.claim_id} ({v.candidate} vs {v.incumbent}"
             + (f", {', '.join(f'{k}={x}' for k, x in v.regime.items())}" if v.regime else "") + ")"]
    lines += [f"- {r}" for r in v.reasons]
    lines += [f"{lens.name}: {lens.status}: {'; '.join(lens.reasons)}" for lens in v.lenses]
    lines.append(f"runs used: candidate {', '.join(v.candidate_runs) or 'none'}; "
                 f"incumbent {', '.join(v.incumbent_runs) or 'none'}")
    return _text("\n".join(lines))


def _timestamp(text: str | None) -> str:
    """``YYYY-MM-DDTHH:MM:SS`` (the Ant schema's pattern: no fraction, no zone)."""
    try:
        when = datetime.fromisoformat(text) if text else datetime.now()
    except ValueError:
        when = datetime.now()
    return when.strftime("%Y-%m-%dT%H:%M:%S")


def junit_xml(checkin: Checkin, verdicts: Sequence[Verdict]) -> bytes:
    """The JUnit document of ``verdicts`` (the check-in's recorded ones, or those just made)."""
    counts = {k: sum(1 for v in verdicts if v.verdict == k) for k in OUTCOME}
    adjudication = checkin.adjudication
    total = {"tests": str(len(verdicts)), "failures": str(counts["REJECT"]), "errors": "0", "time": "0"}
    root = ET.Element("testsuites")  # the Ant schema allows it no attributes; the counts are the suite's
    suite = ET.SubElement(root, "testsuite", {
        "name": _text(f"{checkin.experiment} claims"), "package": _text(checkin.experiment), "id": "0",
        "timestamp": _timestamp(adjudication.time if adjudication else checkin.manifest.finished),
        "hostname": _text(socket.gethostname() or "localhost"), "skipped": str(counts["INCONCLUSIVE"]), **total})
    props = ET.SubElement(suite, "properties")
    m = checkin.manifest
    for name, value in (("checkin", str(checkin.path)), ("checkin_id", m.checkin_id), ("night", m.date),
                        ("template", m.template.path), ("template_sha256", m.template.sha256),
                        ("adjudication", adjudication.id if adjudication else "not recorded"),
                        ("tool_version", tool_version()),
                        ("git_commit", adjudication.git_commit if adjudication else checkin.commit())):
        ET.SubElement(props, "property", {"name": name, "value": _text(value)})
    for v in verdicts:
        case = ET.SubElement(suite, "testcase", {"name": _text(v.claim_id),
                                                 "classname": _text(f"{checkin.experiment}.{m.checkin_id}"), "time": "0"})
        kind = OUTCOME.get(v.verdict, "failure")
        if kind is not None:
            attrs = {"message": _text(v.reasons[0] if v.reasons else v.verdict)}
            if kind == "failure":  # the Ant schema gives a skipped element no type
                attrs["type"] = v.verdict
            child = ET.SubElement(case, kind, attrs)
            child.text = _details(v)
    ET.SubElement(suite, "system-out").text = _text("\n".join(f"{v.verdict:<12} {v.claim_id}" for v in verdicts))
    ET.SubElement(suite, "system-err").text = ""
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def write_junit(path: Path, checkin: Checkin, verdicts: Sequence[Verdict]) -> Path:
    """Write the JUnit file atomically."""
    return atomic_write_bytes(path, junit_xml(checkin, verdicts))
