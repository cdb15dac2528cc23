"""The history stage: every check-in of an output root in one database, trends and steps across nights.

- :mod:`~analysis.history.store`: the DuckDB store under the output root, synced with the
  check-in folders (the source of truth), rebuilt from them on demand;
- :mod:`~analysis.history.series`: an experiment's nights and each variant's level per night;
- :mod:`~analysis.history.detect`: the step rule (numpy only);
- :mod:`~analysis.history.steps`: the steps, with what changed on their night;
- :mod:`~analysis.history.night`: the nightly's append and the night's ``history.json``;
- :mod:`~analysis.history.trends`: ``checkin history``'s tables and trend figures.

A stage like the others (docs/architecture.md, "Layers"): it imports base, plots, schema and
contract, and reads check-ins only through the contract. Import the modules by name.
"""
