"""Campaigns: thousands of SIL bench runs over parameters, scenarios and controllers.

One direction, one module per step:
- `spec`: the campaign file (TOML) read and validated into a `Campaign`; bad input
  raises `CampaignError` (a `ConfigError`: the command exits 2) naming the key;
- `cases`: case index -> scenario, controller and varied values, and the case's bench
  configuration (the values written over the base configuration's data, validated by
  the bench configuration's own loader): deterministic, so any case re-runs alone;
- `executable`: the SIL executables of the campaign built once (content-addressed, by
  `dynogen.sil.build`), and how a worker gets one (its build folder, or the bytes
  shipped as task data and checked against their sha256);
- `runner`: one case, one SIL run: the row (case, values, metrics, pass or fail per
  criterion, run time, the trace's sha256);
- `store`: the rows in DIR, one JSON-lines file per batch written atomically;
- `engine`: the cases on Dask (a LocalCluster, or a scheduler given), resuming;
- `progress`: the progress line; `report`: report.md and the figures.
"""
