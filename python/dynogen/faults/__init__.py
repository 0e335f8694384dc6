"""The fault campaign of the bench loop.

- `catalogue`: the faults of the campaign, each with where, when, how large and the
  criterion it must meet; they set the parameters of the fault-injection models
  (`plant.fault_injection`) that the loop's full schedule
  (`scenarios.simulate.FAULT_SCHEDULE`) holds;
- `campaign`: every case of the catalogue run in the SIL loop, measured from its trace;
  faults.json and faults.md;
- `pil`: a subset through the generated supervisor on the targets.
"""
