"""Software in the loop: the whole HIL loop of `scenarios.simulate` as one C executable.

Three steps, one module each, in one direction:
- `harness`: the C scheduler (templates/sil.c.j2) rendered from simulate's `SCHEDULE`,
  `COLUMN_SOURCES` and `PLANT_MODELS` and the models' signals; no equation or signal is
  named by hand;
- `build`: the generated C of the models of the run (cached per model source, code
  generator and configuration) and the harness compiled into one executable, cached
  under build/sil/<key>/ by a hash of every text, the compiler and the flags;
- `run`: the parameters of every instance (`plant_params`, the controller's
  `params_from_config`) written as raw f64 to a file, the executable run, the raw f64
  rows of the trace columns read back into a `Trace`, and the executable's own timing.
"""
