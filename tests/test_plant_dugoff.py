"""Dugoff tyre (14), standard form: limits, saturation, singular points, symmetry."""
import math

import pytest

from dynogen.config import load_config
from dynogen.plant.dugoff import dugoff_core, dugoff_forces
from dynogen.plant.params import plant_params

P = plant_params(load_config())
CX, CY, LIM = P.cx, P.cy, P.slip_ratio_limit
FZ, MU = 5000.0, 0.4


def textbook(fz, lam, alpha, mu, cx, cy):
    """Dugoff with the drive-positive slip, written out as in the textbook (no guards)."""
    phi = mu * fz * (1 + lam) / (2 * math.sqrt((cx * lam) ** 2 + (cy * math.tan(alpha)) ** 2))
    f = (2 - phi) * phi if phi < 1 else 1.0
    return cx * lam / (1 + lam) * f, cy * math.tan(alpha) / (1 + lam) * f


def test_small_slip_is_linear_in_lambda():
    for lam in (1e-5, -1e-5, 1e-4, -3e-4):
        fx, fy = dugoff_forces(FZ, lam, 0.0, MU, CX, CY, LIM)
        assert fx == pytest.approx(CX * lam, rel=1e-3)
        assert fy == 0.0


def test_small_angle_is_linear_in_tan_alpha():
    for alpha in (1e-5, -2e-4, 1e-3):
        fx, fy = dugoff_forces(FZ, 0.0, alpha, MU, CX, CY, LIM)
        assert fy == pytest.approx(CY * math.tan(alpha), rel=1e-9)
        assert fx == 0.0


def test_agrees_with_the_textbook_form_away_from_the_singular_points():
    for lam in (-0.6, -0.1, -0.01, 0.003, 0.02, 0.1, 0.5, 2.0):
        for alpha in (-0.3, -0.02, 0.001, 0.05, 0.4):
            for fz in (500.0, 5000.0, 9000.0):
                fx, fy = dugoff_forces(fz, lam, alpha, MU, CX, CY, LIM)
                ex, ey = textbook(fz, lam, alpha, MU, CX, CY)
                assert fx == pytest.approx(ex, rel=1e-12, abs=1e-9)
                assert fy == pytest.approx(ey, rel=1e-12, abs=1e-9)


def test_hand_computed_saturated_value():
    # pure slip 0.1, Fz 4000 N, mu 0.4, Cx 5e4: phi = 1600*1.1/(2*5000) = 0.176,
    # f = (2 - 0.176) * 0.176 = 0.321024, Fx = 5e4 * 0.1 / 1.1 * f
    fx, fy = dugoff_forces(4000.0, 0.1, 0.0, 0.4, 5e4, 3e4, LIM)
    assert fx == pytest.approx(5e4 * 0.1 / 1.1 * 0.321024, rel=1e-12)
    assert fy == 0.0


def test_resultant_never_exceeds_mu_fz():
    worst = 0.0
    for lam in [x / 10.0 for x in range(-20, 81)]:
        for alpha in [a / 20.0 for a in range(-31, 32)]:
            for fz, mu in ((300.0, 1.2), (5000.0, 0.4), (5000.0, 0.03), (12000.0, 0.9)):
                fx, fy = dugoff_forces(fz, lam, alpha, mu, CX, CY, LIM)
                assert math.isfinite(fx) and math.isfinite(fy)
                ratio = math.hypot(fx, fy) / (mu * fz)
                assert ratio <= 1.0 + 1e-12
                worst = max(worst, ratio)
    assert worst > 0.97          # and the bound is approached (heavy slip)


def test_f_is_one_beyond_phi_one_and_continuous_there():
    # pure slip: phi = mu Fz (1+l) / (2 Cx l) = 1  at  l* = mu Fz / (2 Cx - mu Fz)
    lam_star = MU * FZ / (2 * CX - MU * FZ)
    below, _ = dugoff_forces(FZ, lam_star * (1 - 1e-9), 0.0, MU, CX, CY, LIM)
    above, _ = dugoff_forces(FZ, lam_star * (1 + 1e-9), 0.0, MU, CX, CY, LIM)
    assert below == pytest.approx(above, rel=1e-6)
    assert below == pytest.approx(MU * FZ / 2, rel=1e-6)
    # in the unsaturated range the force is the linear Cx l / (1 + l), not phi times it
    lam = 0.5 * lam_star
    fx, _ = dugoff_forces(FZ, lam, 0.0, MU, CX, CY, LIM)
    assert fx == pytest.approx(CX * lam / (1 + lam), rel=1e-12)


def test_free_rolling_wheel_corners():
    # printed (14) has F_y proportional to lambda: zero at lambda = 0
    _, fy = dugoff_forces(FZ, 0.0, 0.02, MU, CX, CY, LIM)
    assert fy == pytest.approx(CY * math.tan(0.02), rel=1e-12)


def test_no_load_no_force():
    for fz in (0.0, -1.0, -1e4):
        assert dugoff_forces(fz, 0.1, 0.1, MU, CX, CY, LIM) == (0.0, 0.0)
        assert dugoff_core(fz, 0.1, 0.1, MU, CX, CY, LIM) == (0.0, 0.0, 0.0)


def test_singular_points_give_finite_limits():
    assert dugoff_forces(FZ, 0.0, 0.0, MU, CX, CY, LIM) == (0.0, 0.0)
    # locked wheel and beyond (wheel turning backwards): lambda <= -1
    for lam in (-1.0, -1.0 + 1e-15, -1.5, -50.0):
        for limit in (LIM, 1.0):
            fx, fy = dugoff_forces(FZ, lam, 0.1, MU, CX, CY, limit)
            assert math.isfinite(fx) and math.isfinite(fy)
            assert fx < 0.0 and fy > 0.0
            assert math.hypot(fx, fy) <= MU * FZ * (1 + 1e-12)
    # clipping at the limit: everything below -limit gives the force at -limit
    assert dugoff_forces(FZ, -3.0, 0.1, MU, CX, CY, LIM) == dugoff_forces(FZ, -LIM, 0.1, MU, CX, CY, LIM)
    # a locked wheel (phi = 0) slides with the full adhesion force
    fx, _ = dugoff_forces(FZ, -1.0, 0.0, MU, CX, CY, 1.0)
    assert fx == pytest.approx(-MU * FZ, rel=1e-12)
    # no pole at lambda = +1 (where the printed 1 - lambda would put it)
    fx, _ = dugoff_forces(FZ, 1.0, 0.0, MU, CX, CY, LIM)
    assert 0.9 * MU * FZ < fx < MU * FZ
    # slip angle at +-90 degrees
    for alpha in (math.pi / 2, -math.pi / 2):
        fx, fy = dugoff_forces(FZ, 0.05, alpha, MU, CX, CY, LIM)
        assert math.isfinite(fy) and abs(fy) <= MU * FZ * (1 + 1e-12) and abs(fx) < 1e-6
    # zero adhesion
    assert dugoff_forces(FZ, 0.1, 0.1, 0.0, CX, CY, LIM) == (0.0, 0.0)


def test_symmetry():
    for lam in (-0.5, -0.02, 0.0, 0.01, 0.3):
        for alpha in (0.001, 0.03, 0.2, 1.0):
            fx_p, fy_p = dugoff_forces(FZ, lam, alpha, MU, CX, CY, LIM)
            fx_m, fy_m = dugoff_forces(FZ, lam, -alpha, MU, CX, CY, LIM)
            assert fy_m == -fy_p and fx_m == fx_p          # F_y odd, F_x even in alpha
            assert fy_p > 0.0
            assert (fx_p > 0) == (lam > 0) and (fx_p < 0) == (lam < 0)   # F_x follows lambda


def test_force_is_monotonic_in_slip():
    for alpha in (0.0, 0.05, 0.3):
        prev = -math.inf
        for k in range(-95, 400):
            fx, _ = dugoff_forces(FZ, k / 100.0, alpha, MU, CX, CY, LIM)
            assert fx >= prev
            prev = fx


def test_slope_matches_finite_differences():
    for lam in (-0.8, -0.2, -0.003, 0.0, 0.002, 0.02, 0.2, 1.5):
        for tan_a in (0.0, 0.01, -0.2, 0.6):
            h = 1e-7
            _, _, slope = dugoff_core(FZ, lam, tan_a, MU, CX, CY, LIM)
            up = dugoff_core(FZ, lam + h, tan_a, MU, CX, CY, LIM)[0]
            dn = dugoff_core(FZ, lam - h, tan_a, MU, CX, CY, LIM)[0]
            assert slope == pytest.approx((up - dn) / (2 * h), rel=1e-5, abs=1e-3)
            assert slope >= 0.0
    assert dugoff_core(FZ, -2.0, 0.1, MU, CX, CY, LIM)[2] == 0.0      # clipped: constant force
