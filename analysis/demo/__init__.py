"""The shipped examples' simulators: the space robot's two-site damped least-squares controller
flying an inspection pass (this package; its robot in :mod:`analysis.demo.robot`), and a
fixed-base arm picking and placing (:mod:`analysis.demo.pickplace`).

``checkin simulate CAMPAIGN.yaml --out DIR`` writes one MCAP per run (the campaign's
``simulator:`` picks which); see docs/demo_mission.md and docs/robots.md for the missions, the
controllers and the numbers they produce.

Public entry points (imported lazily by their users; this package imports nothing heavy):

- :func:`analysis.demo.campaign.simulate_campaign`, :data:`analysis.demo.campaign.DEFAULT_CAMPAIGN`
- :func:`analysis.demo.config.load_campaign` (:class:`~analysis.demo.config.CampaignError`)
- :func:`analysis.demo.simulate.simulate_run` -> :class:`~analysis.demo.simulate.RunResult`
- :func:`analysis.demo.mcapio.write_run` / :func:`~analysis.demo.mcapio.encode_run`
"""
