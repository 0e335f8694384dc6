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

from ..ops import FLOAT64


def dugoff_core(fz, slip_ratio, tan_alpha, mu, cx, cy, slip_limit, ops=FLOAT64):
    """(14) in the standard form: (Fx, Fy, dFx/dlambda) from tan(alpha).

    dFx/dlambda (at fixed alpha) is what the wheel integrator linearises with; it is
    0 where lambda is clipped at -slip_limit.

    Written on `ops`: both branches of f(phi) are evaluated and one is selected, so
    every division has a denominator that is not zero in either branch (D where the
    saturated branch is not taken, 1 + lambda where it is not positive, are replaced by
    1); the selected branch computes exactly the operations of the closed form.
    """
    c = ops.const
    zero, one, two, half = c(0.0), c(1.0), c(2.0), c(0.5)
    off = fz <= zero                                      # wheel off the ground: no force
    clipped = slip_ratio < -slip_limit
    s = ops.where(clipped, -slip_limit, slip_ratio)       # 1 + lambda pole guard
    one_s = one + s
    kx = cx * s                                           # Cx lambda
    ky = cy * tan_alpha                                   # Cy tan(alpha)
    d = ops.sqrt(kx * kx + ky * ky)                       # sqrt((Cx l)^2 + (Cy tan a)^2)
    cap = mu * fz * one_s                                 # = 2 D phi
    unsaturated = two * d <= cap                          # phi >= 1 (also D = 0): f = 1
    # phi >= 1: (14) Fx = Cx l / (1 + l), Fy = Cy tan a / (1 + l)
    one_s_div = ops.where(zero < one_s, one_s, one)
    fx_u = kx / one_s_div
    fy_u = ky / one_s_div
    dfx_u = ops.where(clipped, zero, cx / (one_s_div * one_s_div))
    # phi < 1 (here D > 0): f / (1 + lambda) in the cancelled form
    d_div = ops.where(zero < d, d, one)
    phi = cap / (two * d_div)                             # (14) phi
    q = half * mu * fz * (two - phi) / d_div              # f / (1 + lambda), cancelled
    fx_s = kx * q                                         # (14) Fx = Cx l/(1+l) (2-phi) phi
    fy_s = ky * q                                         # (14) Fy = Cy tan a/(1+l) (2-phi) phi
    dd = cx * kx / d_div                                  # dD/dlambda
    dphi = (half * mu * fz - phi * dd) / d_div            # dphi/dlambda
    dq = (-half * mu * fz * dphi - q * dd) / d_div        # dq/dlambda
    dfx_s = ops.where(clipped, zero, cx * q + kx * dq)
    fx = ops.where(off, zero, ops.where(unsaturated, fx_u, fx_s))
    fy = ops.where(off, zero, ops.where(unsaturated, fy_u, fy_s))
    dfx = ops.where(off, zero, ops.where(unsaturated, dfx_u, dfx_s))
    return fx, fy, dfx


def dugoff_forces(fz, slip_ratio, slip_angle, mu, cx, cy, slip_limit, ops=FLOAT64):
    """Longitudinal and lateral tyre force (N) of (14), standard Dugoff form.

    fz: vertical load N; slip_ratio: lambda of (13), drive positive; slip_angle: alpha
    in rad, positive alpha gives positive (leftward) Fy; mu: adhesion coefficient;
    cx: N per unit slip; cy: N/rad; slip_limit: lambda is kept >= -slip_limit.
    tan(alpha) is sin / cos of the portable functions (for |alpha| < pi/2).
    """
    sn, cs = ops.sincos(slip_angle)
    fx, fy, _ = dugoff_core(fz, slip_ratio, sn / cs, mu, cx, cy, slip_limit, ops)
    return fx, fy
