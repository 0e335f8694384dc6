"""Fault injection and the fault campaign of the bench loop.

- `injector`: the fault-injection models: signal corrupters placed in the loop's full
  schedule (`scenarios.simulate.FAULT_SCHEDULE`), written on `ops` like every model, so
  the Python loop and the SIL executable inject the same bits; with no fault they pass
  every value through unchanged, and the everyday schedule leaves them out;
- `catalogue`: the faults of the campaign, each with where, when, how large and the
  criterion it must meet;
- `campaign`: every case of the catalogue run in the SIL loop, measured from its trace;
- `report`: faults.json and the README table.
"""
