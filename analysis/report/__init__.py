"""Report stage: the LaTeX run report, the claims' ledgers, wiki placement and wiki check.

Public entry points (each also a ``checkin`` subcommand):

- :func:`analysis.report.latex.write_report` (``checkin report``)
- :func:`analysis.report.claims.adjudicate` (``checkin adjudicate``: the verdicts of
  :mod:`analysis.adjudication`, recorded in the ledgers)
- :func:`analysis.report.placer.place` (``checkin place``, ``validation/place_wiki_evidence.py``)
- :func:`analysis.report.wiki_check.check_wiki` (``checkin wiki-check``, ``validation/wiki_check.py``)

All read a check-in folder through :func:`analysis.contract.folder.load_checkin`; the
jinja2 templates are in the repository's ``templates/``. Imported lazily by the CLI, so this
package imports nothing at load time.
"""
