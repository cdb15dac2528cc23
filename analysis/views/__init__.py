"""What the outputs show, computed from the check-in contract: shared by the LaTeX report and
the HTML page (two output stages that never import each other).

- :mod:`.distributions`: the distribution behind a claim (one ECDF panel per signal and window
  its metrics reduce, with its statistics and gate bounds) and the zoom a claim shows.
"""
