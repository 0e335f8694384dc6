"""Dugoff tyre model, (14) of the paper in Dugoff's standard form.

With the drive-positive slip ratio of (13), lambda = (omega R - V) / V, the standard
Dugoff model (e.g. Rajamani, Vehicle Dynamics and Control, section on the Dugoff
tyre model) reads

    phi  = mu Fz (1 + lambda) / (2 sqrt((Cx lambda)^2 + (Cy tan alpha)^2))
    f    = (2 - phi) phi   for phi < 1,      f = 1   for phi >= 1
    Fx   = Cx lambda / (1 + lambda) f
    Fy   = Cy tan(alpha) / (1 + lambda) f

Deviations from (14) as printed, each checked against that standard form:
  1. f(phi) = 1 for phi > 1. The printed f = phi would let the force grow without
     bound with mu Fz, and f would jump from 1 to phi at phi = 1.
  2. Fy has no factor lambda. The printed Cy tan(alpha) lambda / (1 - lambda) f gives
     no cornering force at zero slip ratio (a free-rolling wheel could not corner).
  3. (1 + lambda) where (14) prints (1 - lambda): Dugoff's (1 - s) is written for the
     braking slip s = (V - omega R) / V = -lambda; with the drive-positive lambda of
     (13) it becomes 1 + lambda = omega R / V. The printed form would put the pole at
     lambda = +1 (a wheel spinning at twice the road speed) instead of at the locked
     wheel.

Singular points and the limits used (no division by zero anywhere):
  * 1 + lambda -> 0 (locked wheel, omega -> 0 while V > 0; or a wheel turning
    backwards): lambda is kept at or above -tyre.slip_ratio_limit. In the saturated
    branch (phi < 1) the factor (1 + lambda) of phi cancels the 1 / (1 + lambda) of
    the forces, so that branch is evaluated in the cancelled form
    F = mu Fz C s (2 - phi) / (2 D); it stays finite even for a limit of 1. The
    unsaturated branch (phi >= 1) implies 1 + lambda >= 2 Cx |lambda| / (mu Fz) > 0.
  * zero slip ratio and zero slip angle: D = sqrt(...) = 0, phi -> infinity, f = 1 and
    the forces are 0 (their limit). The branch test 2 D <= mu Fz (1 + lambda) is made
    without dividing by D.
  * Fz <= 0 (wheel off the ground): no force.
The resultant never exceeds mu Fz: |F| = mu Fz (1 - phi / 2) for phi < 1 and
|F| = D / (1 + lambda) <= mu Fz / 2 for phi >= 1.
"""
from __future__ import annotations

import math


def dugoff_core(fz: float, slip_ratio: float, tan_alpha: float, mu: float, cx: float,
                cy: float, slip_limit: float) -> tuple[float, float, float]:
    """(14) in the standard form: (Fx, Fy, dFx/dlambda) from tan(alpha).

    dFx/dlambda (at fixed alpha) is what the wheel integrator linearises with; it is
    0 where lambda is clipped at -slip_limit.
    """
    if fz <= 0.0:
        return 0.0, 0.0, 0.0                              # wheel off the ground
    s = slip_ratio
    clipped = s < -slip_limit
    if clipped:
        s = -slip_limit                                   # 1 + lambda pole guard
    one_s = 1.0 + s
    kx = cx * s                                           # Cx lambda
    ky = cy * tan_alpha                                   # Cy tan(alpha)
    d = math.hypot(kx, ky)                                # sqrt((Cx l)^2 + (Cy tan a)^2)
    cap = mu * fz * one_s                                 # = 2 D phi
    if 2.0 * d <= cap:                                    # phi >= 1 (also D = 0): f = 1
        fx = kx / one_s                                   # (14) Fx
        fy = ky / one_s                                   # (14) Fy
        dfx = 0.0 if clipped else cx / (one_s * one_s)
        return fx, fy, dfx
    phi = cap / (2.0 * d)                                 # (14) phi, here < 1 and D > 0
    q = 0.5 * mu * fz * (2.0 - phi) / d                   # f / (1 + lambda), cancelled
    fx = kx * q                                           # (14) Fx = Cx l/(1+l) (2-phi) phi
    fy = ky * q                                           # (14) Fy = Cy tan a/(1+l) (2-phi) phi
    if clipped:
        return fx, fy, 0.0
    dd = cx * kx / d                                      # dD/dlambda
    dphi = (0.5 * mu * fz - phi * dd) / d                 # dphi/dlambda
    dq = (-0.5 * mu * fz * dphi - q * dd) / d             # dq/dlambda
    return fx, fy, cx * q + kx * dq


def dugoff_forces(fz: float, slip_ratio: float, slip_angle: float, mu: float, cx: float,
                  cy: float, slip_limit: float) -> tuple[float, float]:
    """Longitudinal and lateral tyre force (N) of (14), standard Dugoff form.

    fz: vertical load N; slip_ratio: lambda of (13), drive positive; slip_angle: alpha
    in rad, positive alpha gives positive (leftward) Fy; mu: adhesion coefficient;
    cx: N per unit slip; cy: N/rad; slip_limit: lambda is kept >= -slip_limit.
    """
    fx, fy, _ = dugoff_core(fz, slip_ratio, math.tan(slip_angle), mu, cx, cy, slip_limit)
    return fx, fy
