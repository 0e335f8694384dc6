"""Vector sets of any model: the speed controllers' generator picks the model's input
columns (load_model included), the generic generator covers any model's declared
ranges, a model may bring its own; the reference runs any model."""
from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from dynogen import registry
from dynogen.model import input_ranges
from dynogen.verify import ieee, speed_vectors
from dynogen.verify.reference import declarations, run_reference
from dynogen.verify.testing import config
from dynogen.verify.vectors import VectorSet, generate_vectors

sys.path.insert(0, str(Path(__file__).parent / "data"))
import toy_lowpass  # noqa: E402

TOY = toy_lowpass.MODEL
SCALE = 0.1
SPEED = registry.speed_controllers()


def _two_input_toy():
    """The toy low-pass with a second input of a half-open range, and one of none."""
    from dynogen.signals import Signal

    inputs = TOY.inputs + (Signal("gain", range=(0.0, math.inf)), Signal("bias"))

    def step(state, inputs, p, ops):
        u = inputs["u"] * inputs["gain"] + inputs["bias"]
        return TOY.step(state, {"u": u}, p, ops)
    return dataclasses.replace(TOY, name="toy-two", c_prefix="toy_two", inputs=inputs, step=step)


@pytest.mark.parametrize("model", SPEED, ids=lambda m: m.name)
def test_speed_controller_columns_are_the_models_inputs(model):
    vs = generate_vectors(model, config(), scale=SCALE)
    assert vs.names == tuple(s.name for s in model.inputs)
    assert vs.seed == 20241214
    again = generate_vectors(model, config(), scale=SCALE)
    assert again.data.tobytes() == vs.data.tobytes() and again.sequences == vs.sequences
    labels = [lab for lab, _ in vs.sequences]
    for name in vs.names:
        assert f"bad values in {name}" in labels
    assert any("like" in lab for lab in labels)


def test_the_shared_columns_do_not_depend_on_the_other_inputs():
    """A speed controller with more inputs gets the same bits in the columns it shares
    with the default model, except where its own commands close the loop."""
    default = registry.get(registry.DEFAULT)
    bigger = [m for m in SPEED if set(s.name for s in default.inputs) < set(s.name for s in m.inputs)]
    assert bigger, "a speed controller with an input more than the default model's"
    a = generate_vectors(default, config(), scale=SCALE)
    for m in bigger:
        b = generate_vectors(m, config(), scale=SCALE)
        sa = dict((lab, (start, n)) for (lab, n), start in zip(a.sequences, a.starts()))
        for (lab, n), start in zip(b.sequences, b.starts()):
            if lab not in sa or "like" in lab or "load steps" in lab or lab in (
                    "enable and range limits", "bad values in every input"):
                continue                       # closed by the model's commands, or per input
            s0, n0 = sa[lab]
            assert n0 == n, lab
            for col in a.names:
                x = a.data[s0:s0 + n, a.names.index(col)]
                y = b.data[start:start + n, b.names.index(col)]
                assert x.tobytes() == y.tobytes(), (lab, col)


def test_load_model_is_the_drive_motors_load_in_the_closed_loop_sequences():
    m = next(m for m in SPEED if "load_model" in {s.name for s in m.inputs})
    vs = generate_vectors(m, config(), scale=SCALE)
    lo, hi = input_ranges(m, m.params_from_config(config()))["load_model"]
    for (lab, n), start in zip(vs.sequences, vs.starts()):
        if "like" not in lab and "load steps" not in lab:
            continue
        load = vs.data[start:start + n, vs.names.index("load_model")]
        domega = vs.data[start:start + n, vs.names.index("domega_ref")]
        assert np.all(np.isfinite(load)) and np.all((load >= lo) & (load <= hi)), lab
        assert np.ptp(load) > 1.0, lab                     # it moves with the scenario
    # load steps at a fixed speed: the load alternates between the two levels given
    lab = "load steps at 300 rad/s"
    start, n = next((s, k) for (lb, k), s in zip(vs.sequences, vs.starts()) if lb == lab)
    load = vs.data[start:start + n, vs.names.index("load_model")]
    assert set(np.unique(load)) == {120.0, -40.0}
    assert domega is not None


def test_generic_vectors_cover_the_declared_ranges():
    model = _two_input_toy()
    vs = generate_vectors(model, config(), seed=3, scale=SCALE)
    assert vs.names == ("u", "gain", "bias")
    assert vs.data.tobytes() == generate_vectors(model, config(), seed=3, scale=SCALE).data.tobytes()
    assert vs.data.tobytes() != generate_vectors(model, config(), seed=4, scale=SCALE).data.tobytes()
    u, gain, bias = (vs.column(n) for n in vs.names)
    # the range ends and one ulp beyond, in both precisions
    for end, out in ((1000.0, math.inf), (-1000.0, -math.inf)):
        assert (u == end).any() and (u == math.nextafter(end, out)).any()
        assert (u == ieee.beyond(end, "f32", math.copysign(1.0, end))).any()
    assert (gain == 0.0).any() and (gain == -5e-324).any() and (gain < 0.0).any()
    # bad values in every input, inside running sequences (not first in a sequence)
    for name, x in (("u", u), ("gain", gain), ("bias", bias)):
        assert np.isnan(x).any() and (x == math.inf).any() and (x == -math.inf).any(), name
        assert ((x == 0) & np.signbit(x)).any(), name
        assert ((x != 0) & (np.abs(x) < 2.2250738585072014e-308)).any(), name
        assert ((np.abs(x) > 0) & (np.abs(x) < 1.1754944e-38)).any(), name
        assert (vs.data.view(np.uint64)[:, vs.names.index(name)] == 0x7FF0000000000001).any()
        starts = vs.starts()
        bad = np.nonzero(np.isnan(x))[0]
        assert not np.isin(bad, starts).any()
    # random points inside and across the ranges; resets: many short sequences
    assert (np.abs(u[np.isfinite(u)]) > 1000.0).sum() > 10
    assert sum(1 for lab, n in vs.sequences if n < 10) >= 3
    assert len(vs.sequences) > 3 * len(ieee.bad_values())


def test_two_different_nans_never_meet_in_a_generic_sequence():
    """A model without an input guard keeps a NaN; each bad value is alone in its
    sequence, so the payload of a NaN result is defined."""
    vs = generate_vectors(TOY, config(), scale=SCALE)
    for (lab, n), start in zip(vs.sequences, vs.starts()):
        x = vs.data[start:start + n]
        bits = {int(b) for b in x.view(np.uint64)[np.isnan(x)]}
        assert len(bits) <= 1, lab


def test_a_model_may_bring_its_own_vectors():
    def own(cfg, seed, scale):
        return VectorSet(("u",), np.array([[1.0], [2.0], [float("nan")]]), [("own", 3)], seed)
    model = dataclasses.replace(TOY, vectors=own)
    vs = generate_vectors(model, config(), seed=5)
    assert vs.sequences == [("own", 3)] and vs.seed == 5
    bad = dataclasses.replace(TOY, vectors=lambda cfg, seed, scale: VectorSet(
        ("x",), np.zeros((1, 1)), [("x", 1)]))
    with pytest.raises(ValueError, match="columns"):
        generate_vectors(bad, config())


def test_reference_runs_any_model_by_input_name():
    model = _two_input_toy()
    vs = generate_vectors(model, config(), scale=SCALE)
    shuffled = VectorSet(vs.names[::-1], vs.data[:, ::-1].copy(), vs.sequences)
    a, b = run_reference(model, vs, "f64"), run_reference(model, shuffled, "f64")
    assert a.state.tobytes() == b.state.tobytes()
    outs, kinds, states, params = declarations(model, model.params_from_config(config()))
    assert a.output_names == outs == ("y", "status") and kinds == ("f", "u")
    assert a.state_names == states == ("y",) and a.param_names == params == ("a", "y_max")
    with pytest.raises(ValueError, match="no column"):
        run_reference(model, VectorSet(("u",), vs.data[:, :1].copy(), vs.sequences), "f64")


def test_the_speed_controller_generator_names_what_it_needs():
    toy_speed = dataclasses.replace(TOY, role="speed-controller")
    with pytest.raises(ValueError, match="torque_max, adhesion_lever|adhesion_lever"):
        speed_vectors.speed_controller_parts(toy_speed, config(), 1, SCALE)


def test_range_points():
    pts = ieee.range_points(0.0, 1.0)
    assert pts[:3] == [1.0, math.nextafter(1.0, 2.0), float(np.nextafter(np.float32(1), np.float32(2)))]
    assert 0.0 in pts and -5e-324 in pts and 0.99 in pts and 0.01 in pts
    assert ieee.range_points(-math.inf, math.inf) == []
