"""Single-neuron PI speed-tracking controller with RBF Jacobian identification (SNPI-RBF).

Section IV-C of the paper, equations (23)-(29), with the maximum-adhesion limit
(30)-(32) on the output. This module is the single source of the dynamometer
controller: the reference runs it on floats, the code generator traces it with
casadi.SX into C. It is plant-agnostic: `step` sees only its inputs.

One control sample k:
  1. inputs validated (`input_guard`): NaN/Inf/out-of-range -> zero torque, state held;
  2. RBF identification of the bench, input X = [u(k-1), y(k-1), y(k-2)] (normalised),
     target y(k) = measured dyno speed (normalised): hidden layer (25), output (26),
     gradient updates with momentum (27), (28), Jacobian dy/du (29);
  3. single-neuron tuning of Kp, Ki (24) unless |e| > lock_error (gains inherited),
     then clamped to kp <= kp_max, ki in [ki_min, ki_max];
  4. PI output u = Kp e + Ki xc_i (23), (24), clamped to the dyno limit and to the
     adhesion band (32); conditional integration (no integration into saturation);
  5. state health (`health_index`): every updated state is stored with its health
     index H, the sum of the squared shares of five quantities in their bounds
     (config `health_*_max`; and 0.01 (Kp / kp_max)^2): Ki and xc_i as updated, and,
     of the network the sample
     learnt from, the RBF error y - ym of (26), ||B|| and sqrt(sum_j ||X - C_j||^2) of
     (25). A NaN or an infinity anywhere in W, B, C, X, Kp, Ki or xc_i makes H
     non-finite.
     A sample with good inputs whose state(k-1) has H > 1 (or NaN) does not run the
     PI: it commands zero torque, sets STATUS_STATE_RESET and stores the SNPI-RBF
     state of `initial_state` (Table III's B, C, W, zero changes and input history,
     the initial gains, the integral cleared, H = 0); a variant's own state is held.
     The generated C runs the PI only in the branch where the inputs are good and
     H <= 1, so the reset costs nothing in the normal sample.

Deviations from the printed paper (README, "Model notes"):
  * (28) Delta c_ji is printed without the factor h_j; the gradient of J_j with
    respect to c_ji has it, so it is included here.
  * (28) prints x_j for the input of c_ji; it is x_i (input i of node j).
  * the RBF works on normalised signals (x1 = u / rbf_torque_scale, speeds /
    rbf_speed_scale), for which Table III's initial B, C, W are given; (29) is scaled
    back to rad/s per N*m.
  * base widths are kept >= rbf_base_width_min so (25) and (29) never divide by zero.
  * the inherited (momentum) terms alpha (w(k-1) - w(k-2)) of (27), (28) keep the last
    change w(k-1) - w(k-2) in the state rather than w(k-2): the new change is
    Delta w + alpha * (last change), the new weight w(k-1) plus it. The same in exact
    arithmetic, one subtraction and one stored copy fewer per network element; a
    width clamped by its floor keeps the change it actually made.
  * (25) clamps the Gaussian's exponent at EXP_NEG_ARGUMENT_MAX (elementary.exp_neg):
    h_j >= exp(-50) = 1.9e-22.
  * the tuning (24) uses max(dy/du, 0): the Jacobian of a torque-driven inertia is
    positive, and a negative estimate carries no information on the direction of the
    gains: it comes from the DM torque, which the network does not see and which moves
    y and u together (measured: with the raw estimate Kp collapses to 0 in the drive
    cycle and the speed error reaches 10 %). Delta Kp = eta e^2 max(dy/du, 0) >= 0, so Kp
    never falls below its initial value (>= kp_min, checked by the config loader) and
    only the upper clamp kp_max is applied.
"""
from __future__ import annotations

import math
import sys

from ..config import BenchConfig
from .adhesion_limit import clamp, limit_flags, torque_band, windup
from .. import elementary
from ..model import Model, params_in  # noqa: F401  (params_in: re-exported for callers)
from ..signals import Signal
from .input_guard import (SPEED_CONTROLLER_INPUTS, SPEED_CONTROLLER_OUTPUTS, STATUS_BITS,
                          STATUS_ADHESION_LIMITED, STATUS_DISABLED, STATUS_INPUT_FAULT,
                          STATUS_SATURATED, STATUS_STATE_RESET, STATUS_TUNING_LOCKED,
                          guard_inputs, status_word)

RPM = 2.0 * math.pi / 60.0   # rad/s per rpm

INPUTS = SPEED_CONTROLLER_INPUTS

OUTPUTS = SPEED_CONTROLLER_OUTPUTS


def state_signals(m: int, n: int) -> tuple[Signal, ...]:
    return (
        Signal("kp", unit="N*m*s/rad", doc="Kp(k-1)"),
        Signal("ki", unit="N*m/rad", doc="Ki(k-1)"),
        Signal("xi", unit="rad", doc="integral of the speed error xc_i(k-1) (23)"),
        Signal("rbf_x", (n,), doc="RBF input X(k-1) = [u(k-1) / rbf_torque_scale, "
                                  "y(k-1) / rbf_speed_scale, y(k-2) / rbf_speed_scale]"),
        Signal("w", (m,), doc="RBF output weights w_j(k-1)"),
        Signal("w_change", (m,), doc="w_j(k-1) - w_j(k-2), inherited (momentum) term of (27)"),
        Signal("b", (m,), doc="RBF base widths b_j(k-1)"),
        Signal("b_change", (m,), doc="b_j(k-1) - b_j(k-2), inherited (momentum) term of (28)"),
        Signal("c", (m, n), doc="RBF centres c_ji(k-1), node j, input i"),
        Signal("c_change", (m, n), doc="c_ji(k-1) - c_ji(k-2), inherited (momentum) term of (28)"),
        Signal("health", doc="health index of state(k-1) as it was stored (healthy: <= 1; "
                             "above, or NaN: the next sample with good inputs resets)"),
    )


def param_signals(m: int, n: int) -> tuple[Signal, ...]:
    return (
        Signal("ts", unit="s", doc="sample time"),
        Signal("kp_initial", unit="N*m*s/rad"), Signal("ki_initial", unit="N*m/rad"),
        Signal("kp_max", unit="N*m*s/rad"),
        Signal("ki_min", unit="N*m/rad"), Signal("ki_max", unit="N*m/rad"),
        Signal("eta", doc="neuron learning rate (24)"),
        Signal("eta_rbf", doc="RBF learning rate (27),(28)"),
        Signal("alpha", doc="inherited (momentum) coefficient (27),(28)"),
        Signal("lock_error", unit="rad/s", doc="tuning locked while |e| exceeds this"),
        Signal("rbf_torque_scale", unit="N*m"), Signal("rbf_speed_scale", unit="rad/s"),
        Signal("rbf_base_width_min"),
        Signal("b_initial", (m,)), Signal("c_initial", (m, n)), Signal("w_initial", (m,)),
        Signal("torque_max", unit="N*m", doc="dyno torque limit"),
        Signal("j_emulated", unit="kg*m^2", doc="inertia of (32): J1/G^2 + J2 - Jd"),
        Signal("adhesion_lever", unit="m", doc="R_w / G of (32)"),
        Signal("omega_limit", unit="rad/s"), Signal("domega_limit", unit="rad/s^2"),
        Signal("fx_max_limit", unit="N"),
        Signal("health_kp_weight", unit="(N*m*s/rad)^-2", doc="state health index: "
               "0.01 / kp_max^2, weight of Kp^2 (clamped to kp_max: a share <= 0.01)"),
        Signal("health_ki_weight", unit="(N*m/rad)^-2", doc="state health index: "
               "1 / health_ki_max^2, weight of Ki^2"),
        Signal("health_xi_weight", unit="rad^-2", doc="state health index: "
               "1 / health_xi_max^2, weight of xc_i^2"),
        Signal("health_rbf_error_weight", doc="state health index: 1 / health_rbf_error_max^2, "
               "weight of (y - ym)^2"),
        Signal("health_width_weight", doc="state health index: 1 / health_width_max^2, "
               "weight of ||B||^2"),
        Signal("health_centre_weight", doc="state health index: 1 / health_centre_max^2, "
               "weight of sum_j ||X - C_j||^2"),
    )

#: the state entries of the SNPI-RBF that the health check covers and its reset restores
HEALTH_KEYS = ("kp", "ki", "xi", "rbf_x", "w", "w_change", "b", "b_change", "c", "c_change",
               "health")


def _check_health_bounds(ctl) -> None:
    """Table III's initial network and gains must themselves be healthy, or the state
    would be reset on every sample (ConfigError naming the bound)."""
    from ..config import ConfigError

    def norm(values):
        return math.sqrt(sum(v * v for v in values))
    centres = [v for row in ctl.rbf_centres for v in row]
    for key, name, value in (
            ("health_width_max", "controller.rbf_base_widths (Euclidean norm)",
             norm(ctl.rbf_base_widths)),
            ("health_centre_max", "controller.rbf_centres (Euclidean norm)", norm(centres)),
            ("health_rbf_error_max", "controller.rbf_weights (sum of |w_j|, the largest "
             "|ym| of the initial network)", sum(abs(v) for v in ctl.rbf_weights)),
            ("health_ki_max", "controller.ki_initial", ctl.ki_initial)):
        if not value <= getattr(ctl, key):
            raise ConfigError(f"controller.{key} = {getattr(ctl, key)!r} is below {name} "
                              f"= {value:.6g}: the state-health check would reset the "
                              "SNPI-RBF on every sample")


def health_weights(ki_max: float, xi_max: float, rbf_error_max: float, width_max: float,
                   centre_max: float) -> dict:
    """The weights of the state health index (`health_index`): 1 / bound^2 each."""
    return {"health_ki_weight": 1.0 / ki_max ** 2, "health_xi_weight": 1.0 / xi_max ** 2,
            "health_rbf_error_weight": 1.0 / rbf_error_max ** 2,
            "health_width_weight": 1.0 / width_max ** 2,
            "health_centre_weight": 1.0 / centre_max ** 2}


def params_from_config(cfg: BenchConfig) -> dict:
    """Controller parameters (SI) from the bench configuration."""
    ctl, dl, b = cfg.controller, cfg.driveline, cfg.bench
    _check_health_bounds(ctl)
    m, n = ctl.rbf_nodes, ctl.rbf_inputs
    centres = tuple(tuple(ctl.rbf_centres[i][j] for i in range(n)) for j in range(m))
    return {
        "ts": ctl.sample_time,
        "kp_initial": ctl.kp_initial, "ki_initial": ctl.ki_initial,
        "kp_max": ctl.kp_max, "ki_min": ctl.ki_min, "ki_max": ctl.ki_max,
        "eta": ctl.eta, "eta_rbf": ctl.eta_rbf, "alpha": ctl.alpha,
        "lock_error": ctl.lock_error * RPM,
        "rbf_torque_scale": ctl.rbf_torque_scale, "rbf_speed_scale": ctl.rbf_speed_scale,
        "rbf_base_width_min": ctl.rbf_base_width_min,
        "b_initial": tuple(ctl.rbf_base_widths), "c_initial": centres,
        "w_initial": tuple(ctl.rbf_weights),
        "torque_max": ctl.torque_max,
        "j_emulated": dl.part1_inertia / dl.gear_ratio ** 2 + dl.part2_inertia - b.dyno_inertia,
        "adhesion_lever": cfg.vehicle.rolling_radius / dl.gear_ratio,
        "omega_limit": ctl.omega_limit, "domega_limit": ctl.domega_limit,
        "fx_max_limit": ctl.fx_max_limit,
        "health_kp_weight": 0.01 / ctl.kp_max ** 2,
        **health_weights(ctl.health_ki_max, ctl.health_xi_max, ctl.health_rbf_error_max,
                         ctl.health_width_max, ctl.health_centre_max),
    }


def initial_state(p: dict, ops) -> dict:
    """State after init/reset: Table III's initial gains and network, zero history."""
    zero = ops.const(0.0)
    m, n = len(p["w_initial"]), len(p["c_initial"][0])
    return {
        "kp": p["kp_initial"], "ki": p["ki_initial"], "xi": zero,
        "rbf_x": (zero,) * n,
        "w": p["w_initial"], "w_change": (zero,) * m,
        "b": p["b_initial"], "b_change": (zero,) * m,
        "c": p["c_initial"], "c_change": ((zero,) * n,) * m,
        "health": zero,
    }


def rbf_identify(s: dict, x: tuple, yout, p: dict, ops):
    """One RBF identification step: (25)-(29).

    Returns (w, b, c, their changes, dydu normalised)."""
    m = len(s["w"])
    eta_rbf, alpha = p["eta_rbf"], p["alpha"]
    h, wh_b2, wh_d2_b3 = [], [], []
    for j in range(m):                      # node by node: few values live at a time in C
        wj, bj, cj = s["w"][j], s["b"][j], s["c"][j]
        dx = tuple(x[i] - cj[i] for i in range(len(x)))
        dist = dx[0] * dx[0]
        for i in range(1, len(x)):
            dist = dist + dx[i] * dx[i]                                  # ||X - C_j||^2
        bj2 = bj * bj
        h.append(ops.exp_neg(dist / (ops.const(2.0) * bj2)))             # (25)
        # the factors of (28) that do not depend on the error: w_j h_j / b_j^2 and
        # w_j h_j ||X - C_j||^2 / b_j^3, so only three values per node wait for it
        wh_b2.append(wj * h[j] / bj2)
        wh_d2_b3.append(wh_b2[j] * dist / bj)
    ym = s["w"][0] * h[0]
    for j in range(1, m):
        ym = ym + s["w"][j] * h[j]                                       # (26)
    err = yout - ym
    step_err = eta_rbf * err                # eta (y - ym), common to (27) and (28)
    w_new, b_new, c_new, dw, db, dc = [], [], [], [], [], []
    dydu = None
    for j in range(m):                      # node by node: few values live at a time in C
        wj, bj, cj = s["w"][j], s["b"][j], s["c"][j]
        dw.append(step_err * h[j] + alpha * s["w_change"][j])                           # (27)
        w_new.append(wj + dw[j])
        b_new.append(ops.fmax(bj + (step_err * wh_d2_b3[j] + alpha * s["b_change"][j]),  # (28)
                              p["rbf_base_width_min"]))
        db.append(b_new[j] - bj)
        # (28) with h_j: Delta c_ji = g (x_i - c_ji) = -g (c_ji - x_i) with
        # g = eta (y - ym) w_j h_j / b_j^2; c_ji - x_i is formed again here, not kept from (25)
        g = step_err * wh_b2[j]
        dc.append(tuple(alpha * s["c_change"][j][i] - g * (cj[i] - x[i]) for i in range(len(x))))
        c_new.append(tuple(cj[i] + dc[j][i] for i in range(len(x))))
        term = w_new[j] * h[j] * (c_new[j][0] - x[0]) / (b_new[j] * b_new[j])
        dydu = term if dydu is None else dydu + term                                    # (29)
    return tuple(w_new), tuple(b_new), tuple(c_new), (tuple(dw), tuple(db), tuple(dc)), dydu


def health_index(s: dict, x: tuple, yout, updated: dict, p: dict, ops):
    """The health index H stored with state(k) (the algorithm, point 5):

        H = (Ki / Ki_max)^2 + (xc_i / xi_max)^2 + ((y - ym) / error_max)^2
            + (||B|| / width_max)^2 + sum_j ||X - C_j||^2 / centre_max^2
            + 0.01 (Kp / kp_max)^2

    with Ki, xc_i as updated (`updated`) and y - ym, B, C, X of the network the sample
    learnt from (`s`, input X = `x`, target `yout`), formed exactly as (25) and (26) form
    them, so the generated code computes them once. The state is healthy when H <= 1:
    every quantity inside its bound (config `health_*_max`; the weights 1 / bound^2 are
    the parameters `health_*_weight`), and an ellipsoid, not a box: quantities near
    their bounds together fail it sooner. A NaN or an infinity in any weight (the
    Gaussians are >= exp(-50) > 0), width, centre, input, Ki or xc_i makes H NaN or
    inf, so H <= 1 is false. Kp, which (24) clamps to kp_max itself, has a term of at
    most 0.01 (weight 0.01 / kp_max^2) that catches a non-finite Kp inherited under the
    tuning lock. A width needs no lower bound: (28)
    keeps it at or above rbf_base_width_min by a select that passes no NaN. The
    momentum changes have no term of their own: a change enters the state only through
    its element (new = old + change), so a non-finite change makes its element
    non-finite, judged one sample later; a new W, B, C is judged by the next sample's
    index, before that sample runs the PI with it only if the previous index passed.
    One sum and one comparison keep the check within the Cortex-M budget of the step."""
    ym, dists, widths = None, None, None
    for j in range(len(s["w"])):                   # as rbf_identify forms them
        wj, bj, cj = s["w"][j], s["b"][j], s["c"][j]
        dx = tuple(x[i] - cj[i] for i in range(len(x)))
        dist = dx[0] * dx[0]
        for i in range(1, len(x)):
            dist = dist + dx[i] * dx[i]
        bj2 = bj * bj
        h = ops.exp_neg(dist / (ops.const(2.0) * bj2))
        ym = wj * h if ym is None else ym + wj * h
        dists = dist if dists is None else dists + dist
        widths = bj2 if widths is None else widths + bj2
    err = yout - ym
    # the sum of each quantity's squared share of its bound
    return (p["health_centre_weight"] * dists + p["health_width_weight"] * widths
            + p["health_rbf_error_weight"] * (err * err)
            + p["health_xi_weight"] * (updated["xi"] * updated["xi"])
            + p["health_ki_weight"] * (updated["ki"] * updated["ki"])
            + p["health_kp_weight"] * (updated["kp"] * updated["kp"]))


def step(state: dict, inputs: dict, p: dict, ops, signals=INPUTS,
         feedforward=None) -> tuple[dict, dict]:
    """One control sample: (state(k-1), inputs(k)) -> (state(k), outputs(k)).

    For variants (`snpi_rbf_ff`): `signals` are the inputs to validate (INPUTS and
    more); `feedforward(u_in, state, p, ops)`, given the validated inputs and
    state(k-1), returns (speed, torque, state entries): the speed (rad/s) is the y(k)
    that (23)-(29) work on in place of omega_meas (the error e and the RBF's target);
    the torque (N*m, same sign as torque_cmd) is added to the PI output of (24) before
    the clamp to the band of (32) and before the conditional-integration decision; the
    entries (the variant's own state, declared by it) are stored, or held, with the
    rest of the state. Without it (None) the operation sequence is the paper's
    controller alone."""
    s = state
    valid, enabled, u_in = guard_inputs(inputs, p, ops, signals)
    run = ops.logic_and(valid, enabled)
    healthy = s["health"] <= ops.const(1.0)            # state(k-1)'s index, point 5
    active = ops.logic_and(run, healthy)                # the PI runs this sample

    y = u_in["omega_meas"]
    u_ff, ff_state = None, {}
    if feedforward is not None:             # structural: decided at trace time, not on values
        y, u_ff, ff_state = feedforward(u_in, s, p, ops)
    e = u_in["omega_ref"] - y                                            # e(k)
    # RBF identification of the bench (25)-(29): input X = [u(k-1), y(k-1), y(k-2)] and
    # target y(k), normalised; X is kept normalised in the state
    x, y_n = s["rbf_x"], y / p["rbf_speed_scale"]
    w, b, c, (dw, db, dc), dydu_n = rbf_identify(s, x, y_n, p, ops)
    dydu = dydu_n * (p["rbf_speed_scale"] / p["rbf_torque_scale"])
    # single-neuron tuning (24), locked beyond lock_error
    xi_next = s["xi"] + p["ts"] * e                                      # (23) xc_i(k)
    locked = ops.logic_or(e > p["lock_error"], e < -p["lock_error"])
    gain = ops.fmax(dydu, ops.const(0.0))          # a torque-to-speed Jacobian is >= 0
    kp_tuned = ops.fmin(s["kp"] + p["eta"] * e * gain * e, p["kp_max"])   # Delta Kp >= 0
    ki_tuned = clamp(s["ki"] + p["eta"] * e * gain * xi_next, p["ki_min"], p["ki_max"], ops)
    kp = ops.where(locked, s["kp"], kp_tuned)
    ki = ops.where(locked, s["ki"], ki_tuned)
    # PI output (24) inside the dyno and adhesion limits (32), conditional integration
    lo, hi, inertia_torque, adhesion_torque, lo_adh, hi_adh = torque_band(
        u_in["domega_ref"], u_in["fx_max"], p, ops)
    u_try = kp * e + ki * xi_next
    if u_ff is not None:
        u_try = u_try + u_ff
    xi = ops.where(windup(u_try, e, lo, hi, ops), s["xi"], xi_next)
    u_pi = kp * e + ki * xi
    if u_ff is not None:
        u_pi = u_pi + u_ff
    u = clamp(u_pi, lo, hi, ops)

    updated = {
        "kp": kp, "ki": ki, "xi": xi, "rbf_x": (u / p["rbf_torque_scale"], y_n, x[1]),
        "w": w, "w_change": dw, "b": b, "b_change": db, "c": c, "c_change": dc,
    }
    updated["health"] = health_index(s, x, y_n, updated, p, ops)
    # the next state: updated when the PI runs; else Table III's network, gains and a
    # cleared integral when the inputs are good but state(k-1) is not; else held
    restart = initial_state(p, ops)
    held = {key: ops.where_tree(run, restart[key], s[key]) for key in HEALTH_KEYS}
    zero = ops.const(0.0)
    torque = ops.where(active, u, zero)    # zero torque on a fault, disabled or restarted
    dydu_out = ops.where(active, dydu, zero)

    # status word and outputs
    saturated, adhesion_limited = limit_flags(u_pi, lo, hi, lo_adh, hi_adh, p, ops)
    status = status_word((
        (ops.logic_and(active, locked), STATUS_TUNING_LOCKED),
        (ops.logic_and(active, saturated), STATUS_SATURATED),
        (ops.logic_and(active, adhesion_limited), STATUS_ADHESION_LIMITED),
        (ops.logic_not(valid), STATUS_INPUT_FAULT),
        (ops.logic_and(valid, ops.logic_not(enabled)), STATUS_DISABLED),
        (ops.logic_and(run, ops.logic_not(healthy)), STATUS_STATE_RESET),
    ), ops)

    new_state = ops.where_tree(active, {**updated, **ff_state}, {**held, **{
        key: s[key] for key in ff_state}})
    outputs = {
        "torque_cmd": torque, "kp": new_state["kp"], "ki": new_state["ki"], "dydu": dydu_out,
        "inertia_torque": inertia_torque, "adhesion_torque": adhesion_torque,
        "status": status,
    }
    return new_state, outputs


def health_coverage_params(p: dict) -> list[tuple[str, str, dict]]:
    """The decision-coverage campaign's parameter set for the state-health reset: with
    the configured bounds (far above anything the bench reaches) the reset is taken only
    by a defect, so this set tightens two of them to where the vector set's own learning
    and integration cross them: the reset is taken, and the runs continue from Table III."""
    err_max, xi_max = 2.0, 0.02
    return [("tight state-health bounds",
             f"health_rbf_error_max = {err_max:g}, health_xi_max = {xi_max:g} rad",
             dict(p, health_rbf_error_weight=1.0 / err_max ** 2,
                  health_xi_weight=1.0 / xi_max ** 2))]


def _shape(p: dict) -> tuple[int, int]:
    """(m nodes, n inputs) of the RBF network in a parameter dict."""
    return len(p["c_initial"]), len(p["c_initial"][0])


def model_of(name: str, c_prefix: str, doc: str, step_fn, inputs=INPUTS, modules=(),
             title: str = "") -> Model:
    """An SNPI-RBF-shaped speed controller: this module's state, parameters and init."""
    from . import adhesion_limit, input_guard
    return Model(
        name=name, c_prefix=c_prefix, doc=doc,
        algorithm=__doc__[__doc__.index("One control sample"):],
        inputs=inputs, outputs=OUTPUTS,
        state_signals=lambda p: state_signals(*_shape(p)),
        param_signals=lambda p: param_signals(*_shape(p)),
        params_from_config=params_from_config, initial_state=initial_state, step=step_fn,
        traced_modules=(elementary, input_guard, adhesion_limit, sys.modules[__name__])
        + tuple(modules),
        status_bits=STATUS_BITS, status_prefix=input_guard.STATUS_PREFIX,
        role="speed-controller", title=title,
        coverage_params=lambda cfg: health_coverage_params(params_from_config(cfg)))


MODEL = model_of("snpi-rbf", "dynogen_ctrl",
                 "single-neuron PI speed controller with RBF Jacobian identification (23)-(29) "
                 "and the maximum-adhesion limit (30)-(32)", step,
                 title="SNPI-RBF dynamometer speed controller")
