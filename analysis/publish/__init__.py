"""The check-in as people click it and CI systems read it: an output stage beside the LaTeX
report (both read the check-in contract; neither reads the other).

- :mod:`.page`: ``index.html`` in every check-in folder: verdict cards, the headline table,
  every overlay as an interactive plot (uPlot, inlined), each claim's distributions, the
  night in the history, provenance, links to the PDF and the wiki.
- :mod:`.history_index`: ``<root>/history/<experiment>/index.html``, one row per night.
- :mod:`.junit`: the claims as JUnit XML (``--junit FILE``).
- :mod:`.summary`: the check-in as Markdown (``--summary FILE``) for a CI job summary.
- :mod:`.html`: text that shows literally, JSON that cannot end a script, the page's policy.
- :mod:`.numbers`: numbers and changes as plain text.
"""
