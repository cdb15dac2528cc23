"""The demo mission: a two-site damped least-squares controller flying an inspection pass.

``checkin simulate CAMPAIGN.yaml --out DIR`` (handler :func:`analysis.demo.campaign.main`)
writes one MCAP per run in the contract of docs/architecture.md section 3; see
docs/demo_mission.md for the mission, the controller and the numbers it produces.

Public entry points (imported lazily by their users; this package imports nothing heavy):

- :func:`analysis.demo.campaign.simulate_campaign`, :data:`analysis.demo.campaign.DEFAULT_CAMPAIGN`
- :func:`analysis.demo.config.load_campaign` (:class:`~analysis.demo.config.CampaignError`)
- :func:`analysis.demo.simulate.simulate_run` -> :class:`~analysis.demo.simulate.RunResult`
- :func:`analysis.demo.mcapio.write_run` / :func:`~analysis.demo.mcapio.encode_run`
"""
