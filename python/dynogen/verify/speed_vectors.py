"""The vector set of a speed-controller model (role "speed-controller").

Takes a `Model` with the speed controllers' interface, the bench configuration, a seed
and a scale; gives (label, rows) parts whose columns are the model's inputs in
declaration order (`vectors.generate_vectors` makes the VectorSet of them).

Every sequence is first written over the signals a speed controller can be offered in
the bench loop (`SIGNALS`, the names `scenarios.simulate` offers); each model takes the
columns of the inputs it declares. An input the generator has no value for gets a
value inside its declared range (its bad values and range ends are tried all the same).

- closed-loop-like runs: a dyno following DLC-, split-mu- and drive-cycle-like speed
  references (0 to about 1000 rad/s), with accelerations, load disturbances, adhesion
  limits fx_max from 0 to about 3000 N and mu drops; the model itself runs in the loop
  against the bench model (`dynogen.plant.bench`: shaft, dyno torque lag, encoder), so
  omega_meas is the speed the model's own commands produce. The load is known here:
  load_model is the load of the drive motor (its torque less its own rotor's inertia
  torque, as `plant.theoretical_load.dm_shaft_load` defines it);
- the boundaries of the speed controllers' decisions: |e| exactly at a tuning lock
  threshold `lock_error` and one ulp either side (binary64 and binary32), gains driven
  into their clamps (for models with a `lock_error` parameter), torque saturation at the
  dyno limit, the adhesion limit active and inactive, `enable` at and around 0.5 and its
  range ends, every input at and one ulp beyond each end of its declared range;
- bad values in each input (NaN quiet, signalling and negative, +-Inf, +-0, subnormals
  of both precisions, huge magnitudes), inserted into running sequences so that state
  holding and recovery are exercised, and in every input at once;
- random operating points and a random walk near the lock threshold.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..model import Model, input_ranges, params_in
from .ieee import (bad_values, bracket, exact_difference_pair, next_after, range_points,
                   round_to)

#: the signals a speed controller is offered in the bench loop
SIGNALS = ("omega_ref", "domega_ref", "omega_meas", "fx_max", "load_model", "enable")
#: the columns of the hand-written points below (load_model is added to them)
BASE = ("omega_ref", "domega_ref", "omega_meas", "fx_max", "enable")
#: the speed controllers' parameters the decision-boundary sequences aim at
NEEDED = ("torque_max", "adhesion_lever")

Part = tuple[str, np.ndarray]


@dataclass(frozen=True)
class _Bench:
    """The bench model of `dynogen.plant.bench`, used to make closed-loop-like sequences."""
    plant: object             # dynogen.plant.params.PlantParams
    ts: float
    inertia: float            # DM + dyno rotor, kg*m^2
    dm_inertia: float         # DM rotor, kg*m^2
    substeps: int
    gear: float
    radius: float
    wheel_load: float         # N, static load of the driven wheel


def _bench_of(cfg) -> _Bench:
    from ..plant.params import plant_params
    ts = cfg.controller.sample_time
    return _Bench(
        plant=plant_params(cfg),
        ts=ts,
        inertia=cfg.bench.dm_inertia + cfg.bench.dyno_inertia,
        dm_inertia=cfg.bench.dm_inertia,
        substeps=max(1, int(round(ts / cfg.bench.plant_step))),
        gear=cfg.driveline.gear_ratio,
        radius=cfg.vehicle.rolling_radius,
        wheel_load=cfg.vehicle.mass * cfg.vehicle.gravity / 4.0,
    )


class _Columns:
    """Turns rows over SIGNALS into rows over the model's inputs."""

    def __init__(self, model: Model, params: dict):
        self.names = tuple(s.name for s in model.inputs)
        ranges = input_ranges(model, params)
        self.nominal = {name: _inside(0.0, *ranges[name]) for name in self.names}

    def rows(self, signals: dict[str, np.ndarray], n: int) -> np.ndarray:
        out = np.empty((n, len(self.names)))
        for i, name in enumerate(self.names):
            out[:, i] = signals[name] if name in signals else self.nominal[name]
        return out

    def from_base(self, points: Sequence[Sequence[float]], load_model: float = 0.0) -> np.ndarray:
        """Rows from BASE-ordered points, load_model constant."""
        pts = np.asarray(points, dtype=float).reshape(-1, len(BASE))
        sig = {name: pts[:, i] for i, name in enumerate(BASE)}
        sig["load_model"] = np.full(pts.shape[0], load_model)
        return self.rows(sig, pts.shape[0])


def _inside(x: float, lo: float, hi: float) -> float:
    """x if inside [lo, hi], else the middle of a finite range or its finite end."""
    if lo <= x <= hi:
        return x
    if math.isfinite(lo) and math.isfinite(hi):
        return 0.5 * (lo + hi)
    return lo if math.isfinite(lo) else hi


def _closed_loop(model: Model, cols: _Columns, bench: _Bench, params: dict,
                 omega_ref: np.ndarray, domega_ref: np.ndarray, fx_max: np.ndarray,
                 load: np.ndarray, enable: np.ndarray, omega0: float) -> np.ndarray:
    """Run the model's float reference against the bench model; return the inputs it
    saw each sample, in the model's columns.

    The drive motor supplies inertia * domega_ref + load (the load the dyno must
    take); load_model is that torque less the DM rotor's inertia torque.
    """
    from ..ops import FLOAT64
    from ..plant import bench as bench_model

    ops = FLOAT64
    pp = bench.plant
    p = params_in(params, ops)
    state = model.initial_state(p, ops)
    n = omega_ref.size
    seen = {name: np.zeros(n) for name in SIGNALS}
    b = bench_model.initial_bench_state(omega0)
    counts_prev = bench_model.encoder_count(b.theta_d, pp)
    omega_meas = omega0
    for k in range(n):
        torque_dm = bench.inertia * float(domega_ref[k]) + float(load[k])
        offered = {"omega_ref": float(omega_ref[k]), "domega_ref": float(domega_ref[k]),
                   "omega_meas": omega_meas, "fx_max": float(fx_max[k]),
                   "load_model": torque_dm - bench.dm_inertia * float(domega_ref[k]),
                   "enable": float(enable[k])}
        for name in SIGNALS:
            seen[name][k] = offered[name]
        inputs = {name: offered.get(name, cols.nominal[name]) for name in cols.names}
        state, out = model.step(state, inputs, p, ops)
        for _ in range(bench.substeps):
            b = bench_model.bench_step(b, torque_dm, out["torque_cmd"], pp)
        counts = bench_model.encoder_count(b.theta_d, pp)
        omega_meas = bench_model.measured_speed(counts, counts_prev, pp)
        counts_prev = counts
    return cols.rows(seen, n)


def _smooth_profile(n: int, ts: float, levels: Sequence[float],
                    accel_max: float) -> tuple[np.ndarray, np.ndarray]:
    """A speed reference through `levels` with accelerations up to accel_max; the
    acceleration is the exact difference quotient of the speed."""
    omega = np.empty(n)
    w = levels[0]
    targets = list(levels[1:]) or [levels[0]]
    seg = max(1, n // len(targets))
    for k in range(n):
        target = targets[min(k // seg, len(targets) - 1)]
        step_max = accel_max * ts
        w = w + float(np.clip(target - w, -step_max, step_max))
        omega[k] = w
    domega = np.diff(omega, prepend=omega[0]) / ts
    return omega, domega


def _scenario_sequences(model, cols, rng, bench: _Bench, params: dict, scale: float) -> list[Part]:
    """Closed-loop-like runs shaped after the three scenarios and a load-step test."""
    ts = bench.ts
    per_mps = bench.gear / bench.radius          # rad/s of the dyno per m/s of the vehicle
    fz = bench.wheel_load
    seqs = []

    def length(base):
        return max(20, int(base * scale))

    def run(*args):
        return _closed_loop(model, cols, bench, params, *args)

    # DLC: 20 km/h, lane-change wheel speed swings, mu 0.4, tyre load transfer
    n = length(1200)
    t = np.arange(n) * ts
    v = 20.0 / 3.6
    swing = 0.04 * np.sin(2 * np.pi * 0.5 * t) * (t > 0.1)
    omega_ref = v * per_mps * (1.0 + swing)
    domega = np.diff(omega_ref, prepend=omega_ref[0]) / ts
    fx = 0.4 * fz * (1.0 + 0.3 * np.sin(2 * np.pi * 0.5 * t + 0.3))
    load = -0.3 * fx * bench.radius / bench.gear * (1.0 + 0.2 * rng.standard_normal(n))
    seqs.append(("dlc-like 20 km/h", run(omega_ref, domega, fx, load, np.ones(n), omega_ref[0])))

    # split-mu: mu 0.4 -> 0.03 -> 0.4 with drive torque above the low adhesion (spin-up)
    n = length(1200)
    t = np.arange(n) * ts
    omega_ref = np.full(n, v * per_mps)
    mu = np.where((t > 0.2 * t[-1]) & (t < 0.6 * t[-1]), 0.03, 0.4)
    fx = mu * fz
    load = -np.minimum(0.2 * 0.4 * fz, fx * 1.5) * bench.radius / bench.gear
    load += np.where(mu < 0.1, 8.0, 0.0)     # anti-slip lags: drive torque above the grip
    seqs.append(("split-mu-like mu drop", run(omega_ref, np.zeros(n), fx, load, np.ones(n),
                                              omega_ref[0])))

    # drive cycle: accelerations and decelerations up to motorway speed and back
    n = length(2400)
    levels = [0.0, 15 / 3.6 * per_mps, 0.0, 50 / 3.6 * per_mps, 120 / 3.6 * per_mps,
              180 / 3.6 * per_mps, 90 / 3.6 * per_mps, 10.0]
    accel = 3.0 * per_mps                     # 3 m/s^2 at the wheel
    omega_ref, domega = _smooth_profile(n, ts, levels, accel)
    fx = np.clip(0.4 * fz + 600.0 * rng.standard_normal(n).cumsum() / np.sqrt(n), 0.0, 3000.0)
    load = -(0.013 * 2100 * 9.81 / 4 + 0.5 * 1.2 * 0.316 * 2.22 / 4 * (omega_ref / per_mps) ** 2) \
        * bench.radius / bench.gear
    seqs.append(("drive-cycle-like 0-1000 rad/s", run(omega_ref, domega, fx, load, np.ones(n), 0.0)))

    # load steps at fixed speeds: errors beyond the lock threshold, saturation, recovery
    for w in (0.0, 300.0, 950.0):
        n = length(500)
        k = np.arange(n)
        load = np.where((k // max(1, n // 5)) % 2 == 1, 120.0, -40.0)
        fx = np.where(k < n // 2, 3000.0, 900.0)
        seqs.append((f"load steps at {w:g} rad/s",
                     run(np.full(n, w), np.zeros(n), fx, load, np.ones(n), w)))
    return seqs


def _boundary_sequences(model: Model, cols: _Columns, params: dict) -> list[Part]:
    """Points at and around every decision of the step, one per sample, each after a
    short settling run."""
    seqs = []
    fx_nominal = 2000.0

    def seq(label, points, settle=(0.0, 0.0, 0.0, fx_nominal, 1.0), n_settle=8):
        rows = [settle] * n_settle + list(points)
        seqs.append((label, cols.from_base(rows)))

    if "lock_error" in params:
        # tuning lock: |e| exactly at lock_error, and one ulp either side, per precision
        for precision in ("f64", "f32"):
            lock = round_to(params["lock_error"], precision)
            targets = [lock, next_after(lock, math.inf, precision),
                       next_after(lock, -math.inf, precision)]
            targets += [-x for x in targets]
            points = []
            for y in (0.0, 37.5, 111.8, 733.0):
                y = round_to(y, precision)
                for e in targets:
                    r = exact_difference_pair(y, e, precision)
                    if r is not None:
                        points.append((r, 0.0, y, fx_nominal, 1.0))
                        points.append((y, 0.0, y, fx_nominal, 1.0))
                if y != 0.0:
                    # no exact pair at this speed: the two references whose errors
                    # bracket +-lock_error most tightly
                    for sign in (1.0, -1.0):
                        for r in bracket(y, sign * lock, precision):
                            points.append((r, 0.0, y, fx_nominal, 1.0))
                            points.append((y, 0.0, y, fx_nominal, 1.0))
            seq(f"lock threshold ({precision})", points, settle=(0.0, 0.0, 0.0, fx_nominal, 1.0))

        # gains into their clamps: an error held just below the lock threshold (kp moves
        # by eta e^2 dy/du per sample, ki by eta e dy/du xi). Held positive, both gains
        # grow (kp into kp_max); then reversed, e and the integral xi have opposite signs
        # and ki falls into ki_min. Operating points and lengths are those where the
        # identified dy/du does so within the run.
        lock = params["lock_error"]
        for y, n_up, n_down in ((200.0, 1500, 600), (400.0, 1500, 600), (50.0, 1000, 0)):
            pts = ([(y + 0.95 * lock, 0.0, y, fx_nominal, 1.0)] * n_up
                   + [(y - 0.95 * lock, 0.0, y, fx_nominal, 1.0)] * n_down)
            seq(f"gain drift at {y:g} rad/s, e=+0.95*lock then -0.95*lock", pts, n_settle=0)

    # torque saturation at the dyno limit (adhesion band wider than the dyno limit),
    # adhesion limit active (narrow band) and inactive
    lever = params["adhesion_lever"]
    wide = 1.5 * params["torque_max"] / lever
    pts = []
    for e in (60.0, -60.0, 200.0, -200.0, 0.5, -0.5):
        for fx in (wide, 10 * wide, 3000.0, 500.0, 50.0, 0.0):
            for domega in (0.0, 2000.0, -2000.0):
                pts.append((100.0 + e, domega, 100.0, fx, 1.0))
    seq("saturation and adhesion band", pts, settle=(100.0, 0.0, 100.0, fx_nominal, 1.0))

    # enable and the ends of every declared range, one ulp beyond in both precisions
    normal = {"omega_ref": 10.0, "domega_ref": 0.0, "omega_meas": 9.0, "fx_max": fx_nominal,
              "load_model": 0.0, "enable": 1.0}
    settle = [normal[name] if name in normal else cols.nominal[name] for name in cols.names]
    rows = [settle] * 8
    for en in (0.0, -0.0, 0.5, math.nextafter(0.5, 1.0), math.nextafter(0.5, 0.0), 1.0,
               math.nextafter(1.0, 2.0), -5e-324, float(np.nextafter(np.float32(0.5), np.float32(1))),
               float(np.nextafter(np.float32(1.0), np.float32(2)))):
        rows.append([en if name == "enable" else v for name, v in zip(cols.names, settle)])
    ranges = input_ranges(model, params)
    for i, name in enumerate(cols.names):
        if name == "enable":
            continue
        for v in range_points(*ranges[name]):
            row = list(settle)
            row[i] = v
            rows += [row, list(settle)]
    seqs.append(("enable and range limits", np.array(rows, dtype=float)))
    return seqs


def _bad_value_sequences(cols: _Columns, rng, extra) -> list[Part]:
    """Every bad value in every input, inside a running sequence: state must be held
    while the input is bad and the controller recover afterwards."""
    seqs = []
    bad = bad_values()
    for col, name in enumerate(cols.names):
        w = 80.0 + 40.0 * col
        load = float(extra.uniform(-100.0, 100.0))

        def at(omega_ref, domega_ref, omega_meas):
            return cols.from_base([(omega_ref, domega_ref, omega_meas, 1500.0, 1.0)], load)[0]

        noise = rng if name in BASE else extra           # the others' sequences stay the same
        rows = []
        for i, v in enumerate(bad):
            for _ in range(3):                           # normal operation
                rows.append(at(w + 0.3 * noise.standard_normal(), 5.0, w))
            row = at(w + 0.3, 5.0, w)
            row[col] = v
            rows += [row] * (3 if i % 4 == 0 else 1)     # runs of bad values
        rows += [at(w, 0.0, w)] * 5
        seqs.append((f"bad values in {name}", np.array(rows)))
    # several bad inputs at once
    rows = []
    for v in bad:
        rows.append(np.full(len(cols.names), v))
        rows.append(cols.from_base([(50.0, 0.0, 49.0, 1000.0, 1.0)])[0])
    seqs.append(("bad values in every input", np.array(rows)))
    return seqs


def _random_sequences(cols: _Columns, rng, extra, params: dict, scale: float) -> list[Part]:
    """Independent random points over the operating ranges (state carried along)."""
    lock = params.get("lock_error", 1.0)
    n = max(50, int(800 * scale))
    omega = rng.uniform(0.0, 1000.0, n)
    e = rng.normal(0.0, 2.0 * lock, n) * rng.choice([1.0, 10.0], n, p=[0.8, 0.2])
    domega = rng.normal(0.0, 300.0, n) * rng.choice([1.0, 10.0], n, p=[0.9, 0.1])
    fx = rng.uniform(0.0, 3000.0, n)
    enable = rng.choice([1.0, 0.0], n, p=[0.95, 0.05])
    sig = {"omega_ref": omega + e, "domega_ref": domega, "omega_meas": omega, "fx_max": fx,
           "enable": enable, "load_model": extra.normal(0.0, 60.0, n)}
    seqs = [("random operating points", cols.rows(sig, n))]
    # a slow random walk (states evolving smoothly, no plant)
    n = max(50, int(800 * scale))
    y = 200.0 + np.cumsum(rng.normal(0.0, 0.5, n))
    r = y + rng.normal(0.0, 0.6 * lock, n)
    sig = {"omega_ref": r, "domega_ref": rng.normal(0.0, 20.0, n), "omega_meas": y,
           "fx_max": np.full(n, 2500.0), "enable": np.ones(n),
           "load_model": 20.0 + np.cumsum(extra.normal(0.0, 0.5, n))}
    seqs.append(("random walk near the lock threshold", cols.rows(sig, n)))
    return seqs


def speed_controller_parts(model: Model, cfg, seed: int, scale: float) -> list[Part]:
    """The (label, rows) parts of a speed-controller model's vector set."""
    params = model.params_from_config(cfg)
    missing = [k for k in NEEDED if k not in params]
    if missing:
        raise ValueError(f"model {model.name}: the speed-controller vector set needs the "
                         f"parameters {', '.join(missing)}; give the model its own "
                         "Model.vectors")
    cols = _Columns(model, params)
    rng = np.random.default_rng(seed)
    # the signals the first speed controllers did not take draw from their own stream,
    # so the sequences of the others are the same bits with or without them
    extra = np.random.default_rng([seed, 1])
    bench = _bench_of(cfg)
    parts = []
    parts += _scenario_sequences(model, cols, rng, bench, params, scale)
    parts += _boundary_sequences(model, cols, params)
    parts += _bad_value_sequences(cols, rng, extra)
    parts += _random_sequences(cols, rng, extra, params, scale)
    return parts
