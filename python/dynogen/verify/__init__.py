"""Verification: a model's generated C is shown to compute its Python reference's bits.

Every stage takes a `dynogen.model.Model` (and nothing here names one); data flows one
way, each module taking only from those above it:

- `ieee`: IEEE-754 helpers (rounding, neighbours, the bad values, exact differences);
- `speed_vectors`, `generic_vectors`: the vector sets of speed controllers
  (closed-loop-like, decision boundaries, bad values) and of any other model (from the
  declared input ranges), as labelled parts;
- `vectors`: `generate_vectors(model, ...)` (or the model's own `Model.vectors`) and the
  little-endian binary formats of vector files (.dgv) and result files (.dgr), shared by
  every harness and the firmware;
- `layout`: the record layout of a model's runs (input, output, state and parameter
  element names);
- `reference`: the Python reference run of a model over a vector set (outputs and every
  state element per step) and the ULP-distance comparison (NaN equal only to the same
  NaN bits, -0.0 and +0.0 distinct);
- `sources`: where a model's C is (or generating it); `ctext`: the C text of the
  harnesses and test programs, rendered from the Jinja2 templates in templates/;
  `instrument`: decision-coverage instrumentation of a generated source;
- `cbuild`: cffi (API mode) host builds, one extension per model with both precisions,
  cached by a hash of the model's prefix, sources and flags, gcc/clang x -O0/-O2/-O3;
  `Build.run` plays a vector set through the C in one call;
- `backtoback`: open loop, C against the reference per signal by ULP distance, the
  compiler matrix, the f32-vs-f64 deviation;
- `faults`: the fault-handling check, from the model's input ranges and status bits;
- `coverage`, `intervals`: decision coverage of the generated step (instrumented build)
  and the interval proof that tells dead selects from vector-set gaps;
- `sanitize`: a standalone vector-file runner under ASan + UBSan;
- `closedloop`: speed controllers only: the scenarios with the C in the loop
  (`CController`), traces compared bit for bit with the Python reference's;
- `suite`, `report`: the whole `dynogen verify --model NAME|all` run and its
  verify.json / report.md (one section per model);
- `testing`: helpers of the verification tests and the benchmark;
- `pil`: processor-in-the-loop on QEMU (Cortex-M4F, Cortex-M7) with the firmware stub.

Input faults (`faults`; checked on every run, identical in Python and C since the runs
are bit for bit the same): an input is valid when it lies in its declared range
(`Signal.range`); NaN is always invalid. A model with an INPUT_FAULT status bit sets it
alone while any input is invalid, holds its whole state and never computes with or
stores a NaN or an infinity; a speed controller also commands torque_cmd = +0.0, and a
valid enable <= 0.5 gives its DISABLED bit with the same zero torque and held state.
The next valid, enabled sample runs normally (no reset needed).
"""
