"""Vector set, file formats, reference runner and ULP helpers (dynogen.verify)."""
from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from dynogen.config import load_config
from dynogen.controller.snpi_rbf import params_from_config
from dynogen.verify.reference import (NAN_MISMATCH, compare_results, ordered, run_reference,
                                      ulp_distance)
from dynogen.verify.vectors import (INPUT_NAMES, FormatError, VectorSet,
                                    generate_vectors, read_results, read_vectors, write_results,
                                    write_vectors)

SCALE = 0.3


@pytest.fixture(scope="module")
def vectors():
    return generate_vectors(scale=SCALE)


@pytest.fixture(scope="module")
def params():
    return params_from_config(load_config())


@pytest.fixture(scope="module")
def reference64(vectors):
    return run_reference(vectors, "f64")


def test_generation_is_deterministic(vectors):
    again = generate_vectors(scale=SCALE)
    assert again.data.tobytes() == vectors.data.tobytes()
    assert again.sequences == vectors.sequences
    other = generate_vectors(seed=1, scale=SCALE)
    assert other.data.tobytes() != vectors.data.tobytes()


def test_operating_ranges_covered(vectors):
    finite = np.isfinite(vectors.data).all(axis=1)
    speed = vectors.column("omega_meas")[finite]
    fx = vectors.column("fx_max")[finite]
    accel = vectors.column("domega_ref")[finite]
    assert speed.min() <= 0.0 and speed.max() >= 900.0
    assert fx.min() <= 0.0 and fx.max() >= 2900.0
    assert accel.min() < -100.0 and accel.max() > 100.0
    closed = [n for label, n in vectors.sequences if "like" in label]
    assert len(closed) >= 3 and min(closed) >= 300      # long closed-loop-like runs


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_lock_threshold_hit_exactly(vectors, params, precision):
    data = vectors.as_precision(precision)
    ref, meas = data[:, 0], data[:, 2]
    dt = data.dtype.type
    lock = dt(params["lock_error"])
    with np.errstate(invalid="ignore", over="ignore"):
        e = ref - meas
    assert np.count_nonzero(e == lock) >= 1 and np.count_nonzero(e == -lock) >= 1
    assert np.count_nonzero(e == np.nextafter(lock, dt(np.inf))) >= 1
    assert np.count_nonzero(e == np.nextafter(lock, dt(0))) >= 1


def test_bad_values_in_every_input(vectors):
    for col, name in enumerate(INPUT_NAMES):
        x = vectors.data[:, col]
        assert np.isnan(x).any(), name
        assert (x == np.inf).any() and (x == -np.inf).any(), name
        assert ((x == 0) & np.signbit(x)).any(), name                       # -0.0
        assert ((x != 0) & (np.abs(x) < 2.2250738585072014e-308)).any(), name   # f64 subnormal
        assert ((np.abs(x) > 0) & (np.abs(x) < 1.1754944e-38)).any(), name
        assert (np.abs(x) >= 1e300).any(), name
    bits = vectors.data.view(np.uint64)
    assert (bits == 0xFFF8000000000000).any()                                # negative NaN
    assert (bits == 0x7FF0000000000001).any()                                # signalling NaN


def test_decisions_taken_both_ways(reference64, params):
    st = reference64.outputs["status"]
    run = (st & 24) == 0
    for bit in (1, 2, 4, 8, 16):          # locked, saturated, adhesion, input fault, disabled
        assert (st & bit).any() and not (st & bit).all(), bit
    kp, ki = reference64.outputs["kp"], reference64.outputs["ki"]
    # kp only grows (its increment eta e^2 max(dy/du, 0) is >= 0): its lower clamp
    # cannot act; ki_max is infinite
    assert (run & (kp == params["kp_max"])).any()
    assert (run & (ki == params["ki_min"])).any()
    # adhesion limit inactive while saturated at the dyno limit, too
    assert ((st & 2).astype(bool) & ~(st & 4).astype(bool)).any()
    assert np.isfinite(reference64.state).all()        # bad inputs never reach the state


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_vector_file_round_trip(tmp_path, vectors, precision):
    path = write_vectors(tmp_path / "v.dgv", vectors, precision)
    back, prec = read_vectors(path)
    assert prec == precision
    assert back.names == vectors.names and back.sequences == vectors.sequences
    assert back.data.tobytes() == vectors.as_precision(precision).tobytes()   # bits, NaNs too
    raw = path.read_bytes()
    assert raw[:8] == b"DYNGVEC\0"
    version, size, k, n, s, offset = struct.unpack_from("<6I", raw, 8)
    assert (version, size, k, n, s) == (1, 8 if precision == "f64" else 4, 5,
                                        vectors.n_steps, len(vectors.sequences))
    assert offset % 8 == 0 and len(raw) == offset + n * k * size


def test_vector_file_errors(tmp_path, vectors):
    path = write_vectors(tmp_path / "v.dgv", vectors.head(50), "f64")
    raw = bytearray(path.read_bytes())
    (tmp_path / "trunc.dgv").write_bytes(raw[:-3])
    with pytest.raises(FormatError, match="bytes"):
        read_vectors(tmp_path / "trunc.dgv")
    raw[0] = ord("X")
    (tmp_path / "magic.dgv").write_bytes(raw)
    with pytest.raises(FormatError, match="magic"):
        read_vectors(tmp_path / "magic.dgv")
    with pytest.raises(ValueError):
        VectorSet(INPUT_NAMES, np.zeros((3, 5)), [("a", 2)])


@pytest.mark.parametrize("names", [True, False])
def test_result_file_round_trip(tmp_path, vectors, names):
    res = run_reference(vectors.head(40), "f32")
    res.metrics = {"step_stack_peak": 123, "instance_bytes": 464}
    path = write_results(tmp_path / "r.dgr", res, names=names)
    if names:
        back = read_results(path)
    else:
        back = read_results(path, res.output_names, res.state_names, res.param_names)
    assert back.precision == "f32" and back.metrics == res.metrics
    assert back.output_kinds == res.output_kinds and back.state_names == res.state_names
    assert compare_results(res, back).equal
    assert back.params.tobytes() == res.params.tobytes()
    if not names:
        with pytest.raises(FormatError, match="do not match"):
            read_results(path, res.output_names, res.state_names[:-1])


def test_reference_resets_per_sequence_and_uses_precision(vectors):
    one = vectors.head(60)
    n = one.n_steps
    twice = VectorSet(one.names, np.concatenate([one.data, one.data]),
                      one.sequences + one.sequences)
    r = run_reference(twice, "f32")
    assert r.state.dtype == np.float32 and r.outputs["status"].dtype == np.uint32
    assert r.state[:n].tobytes() == r.state[n:].tobytes()
    r64 = run_reference(one, "f64")
    assert r64.state.dtype == np.float64
    gap = np.abs(r64.outputs["torque_cmd"] - r.outputs["torque_cmd"][:n].astype(np.float64))
    assert gap.max() > 0.0         # f32 is really single precision


def test_ulp_distance_rules():
    f = np.float64
    a = np.array([0.0, -0.0, 1.0, 1.0, np.inf, -5e-324, np.nan], dtype=f)
    b = np.array([-0.0, 0.0, np.nextafter(1.0, 2.0), 1.0, np.inf, 5e-324, np.nan], dtype=f)
    d = ulp_distance(a, b)
    assert list(d[:6]) == [1, 1, 1, 0, 0, 3]
    assert d[6] == 0                                   # same NaN bits
    other_nan = np.array([0x7FF8000000000001], dtype=np.uint64).view(f)
    assert ulp_distance(np.array([np.nan]), other_nan)[0] == NAN_MISMATCH
    assert ulp_distance(np.array([np.nan]), np.array([1.0]))[0] == NAN_MISMATCH
    big = ulp_distance(np.array([-np.inf]), np.array([np.inf]))[0]
    assert big == 2 * 0x7FF0000000000000 + 1                           # no overflow
    x32 = np.array([1.0, -0.0], dtype=np.float32)
    y32 = np.array([np.nextafter(np.float32(1.0), np.float32(0.0)), 0.0], dtype=np.float32)
    assert list(ulp_distance(x32, y32)) == [1, 1]
    o = ordered(np.array([-1.0, -0.0, 0.0, 1.0]))
    assert list(np.diff(o) > 0) == [True, True, True]
    assert list(ulp_distance(np.array([3], np.uint32), np.array([5], np.uint32))) == [2]
    with pytest.raises(TypeError):
        ulp_distance(np.zeros(1, np.float32), np.zeros(1, np.float64))


def test_compare_reports_first_mismatch(vectors):
    one = vectors.head(80)
    ref = run_reference(one, "f64")
    got = run_reference(one, "f64")
    assert compare_results(ref, got).equal
    got.state[17, 3] = np.nextafter(got.state[17, 3], math.inf)
    got.outputs["status"][20] ^= 1
    cmp = compare_results(ref, got)
    assert not cmp.equal
    bad = {s.name: s for s in cmp.mismatching()}
    assert set(bad) == {f"state.{ref.state_names[3]}", "status"}
    s = bad[f"state.{ref.state_names[3]}"]
    assert s.max_ulp == 1 and s.first_mismatch["step"] == 17
    got2 = run_reference(one, "f64")
    got2.params = got2.params.copy()
    got2.params[0] *= 2
    assert any("parameter" in p for p in compare_results(ref, got2).problems)
