"""Verification: the generated C is shown to compute the Python reference's bits.

- `vectors`: the deterministic input vector set (operating ranges, decision
  boundaries, bad values, closed-loop-like sequences) and the little-endian binary
  formats of vector files (.dgv) and result files (.dgr), shared by every harness;
- `reference`: the Python reference run over a vector set (outputs and every state
  element per step) and the ULP-distance comparison (NaN equal only to the same NaN
  bits, -0.0 and +0.0 distinct);
- `cbuild`: cffi (API mode) host builds of the generated C with the numeric flags,
  cached by a hash of sources and flags, gcc/clang x -O0/-O2/-O3, and a C harness
  that runs N steps per call;
- `backtoback`: open loop, C against the reference per signal by ULP distance, the
  compiler matrix, the f32-vs-f64 deviation and the input-fault behaviour checks;
- `closedloop`: the scenarios with the C controller in the loop (`CController`),
  traces compared bit for bit with the Python controller's;
- `coverage`, `intervals`: decision coverage of the generated step (instrumented
  build) and the interval proof that tells dead selects from vector-set gaps;
- `sanitize`: a standalone vector-file runner under ASan + UBSan;
- `suite`, `report`: the whole `dynogen verify` run and its verify.json / report.md;
- `testing`: helpers of the verification tests and benchmark;
- `pil`: processor-in-the-loop on QEMU (Cortex-M4F, Cortex-M7) with the firmware
  stub: bit-for-bit comparison and the target metrics (instructions per step, code
  size, stack, RAM).

Input faults (controller/input_guard.py; checked on every run by
`backtoback.fault_behaviour`, identical in Python and C since the runs are bit for
bit the same): an input is valid when it lies in its documented range (|omega_ref|,
|omega_meas| <= omega_limit, |domega_ref| <= domega_limit, 0 <= fx_max <=
fx_max_limit, 0 <= enable <= 1); NaN and +-Inf are invalid. While any input is invalid
the controller sets STATUS_INPUT_FAULT alone, commands torque_cmd = +0.0, reports
dydu = 0 and holds its whole state; invalid inputs are replaced by 0 before any
arithmetic, so no NaN or infinity is ever computed with or stored. A valid enable
<= 0.5 gives STATUS_DISABLED with the same zero torque and held state. The next
valid, enabled sample runs normally (no reset needed).
"""
