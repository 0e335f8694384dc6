"""Typed, frozen objects for the bench configuration and their validation rules.

Each field carries the unit the TOML entry must state and the range it must lie in.
`dynogen.config.loader` turns a TOML file into these objects or raises
`ConfigError` naming the key, the value and what was expected.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any


class ConfigError(ValueError):
    """A configuration value is missing, unknown, of the wrong type or out of range."""


def spec(unit: str, lo: float = -math.inf, hi: float = math.inf, *, lo_open: bool = False,
         kind: str = "real", shape: tuple[int, ...] = ()) -> Any:
    """Declare a config field: expected unit, closed/open lower bound, upper bound, kind."""
    return field(metadata={"unit": unit, "lo": lo, "hi": hi, "lo_open": lo_open,
                           "kind": kind, "shape": shape})


@dataclass(frozen=True)
class Vehicle:
    mass: float = spec("kg", 0.0, lo_open=True)
    cg_to_front_axle: float = spec("m", 0.0, lo_open=True)
    cg_to_rear_axle: float = spec("m", 0.0, lo_open=True)
    wheelbase: float = spec("m", 0.0, lo_open=True)
    track_front: float = spec("m", 0.0, lo_open=True)
    track_rear: float = spec("m", 0.0, lo_open=True)
    yaw_inertia: float = spec("kg*m^2", 0.0, lo_open=True)
    cg_height: float = spec("m", 0.0)
    wheel_radius: float = spec("m", 0.0, lo_open=True)
    rolling_radius: float = spec("m", 0.0, lo_open=True)
    rolling_resistance: float = spec("1", 0.0, 0.1)
    drag_coefficient: float = spec("1", 0.0, 2.0)
    frontal_area: float = spec("m^2", 0.0, 20.0)
    mass_factor: float = spec("1", 1.0, 2.0)
    driveline_efficiency: float = spec("1", 0.0, 1.0, lo_open=True)
    road_grade: float = spec("rad", -0.5, 0.5)
    gravity: float = spec("m/s^2", 9.0, 10.0)


@dataclass(frozen=True)
class Tyre:
    mu_nominal: float = spec("1", 0.0, 1.2, lo_open=True)
    longitudinal_stiffness: float = spec("N", 0.0, lo_open=True)
    cornering_stiffness: float = spec("N/rad", 0.0, lo_open=True)
    slip_speed_floor: float = spec("m/s", 0.0, 10.0, lo_open=True)
    slip_ratio_limit: float = spec("1", 0.0, 1.0, lo_open=True)


@dataclass(frozen=True)
class Driveline:
    wheel_inertia: float = spec("kg*m^2", 0.0, lo_open=True)
    part1_inertia: float = spec("kg*m^2", 0.0, lo_open=True)
    part2_inertia: float = spec("kg*m^2", 0.0, lo_open=True)
    gear_ratio: float = spec("1", 0.0, 50.0, lo_open=True)
    dm_inertia: float = spec("kg*m^2", 0.0, lo_open=True)
    dm_torque_max: float = spec("N*m", 0.0, lo_open=True)
    dm_speed_max: float = spec("rad/s", 0.0, lo_open=True)
    dm_torque_time_constant: float = spec("s", 0.0, 1.0, lo_open=True)


@dataclass(frozen=True)
class Bench:
    dm_inertia: float = spec("kg*m^2", 0.0, lo_open=True)
    dyno_inertia: float = spec("kg*m^2", 0.0, lo_open=True)
    shaft_damping_ratio: float = spec("1", 0.0, 10.0)
    shaft_stiffness: float = spec("N*m/rad", 0.0, lo_open=True)
    dyno_torque_max: float = spec("N*m", 0.0, lo_open=True)
    dyno_speed_max: float = spec("rad/s", 0.0, lo_open=True)
    dyno_torque_time_constant: float = spec("s", 0.0, 1.0, lo_open=True)
    encoder_counts_per_rev: int = spec("1/rev", 1, 2 ** 24, kind="int")
    plant_step: float = spec("s", 0.0, 0.01, lo_open=True)


@dataclass(frozen=True)
class Controller:
    sample_time: float = spec("s", 0.0, 0.1, lo_open=True)
    overrun_trip_count: int = spec("1", 1, 1000, kind="int")
    kp_initial: float = spec("N*m*s/rad", 0.0)
    ki_initial: float = spec("N*m/rad", 0.0)
    kp_min: float = spec("N*m*s/rad", 0.0)
    kp_max: float = spec("N*m*s/rad", 0.0)
    ki_min: float = spec("N*m/rad", 0.0)
    ki_max: float = spec("N*m/rad", 0.0)
    eta: float = spec("1", 0.0, 1.0)
    eta_rbf: float = spec("1", 0.0, 1.0)
    alpha: float = spec("1", 0.0, 1.0)
    rbf_inputs: int = spec("1", 3, 3, kind="int")
    rbf_nodes: int = spec("1", 1, 64, kind="int")
    rbf_base_widths: tuple[float, ...] = spec("1", 0.0, lo_open=True, kind="vector")
    rbf_centres: tuple[tuple[float, ...], ...] = spec("1", kind="matrix")
    rbf_weights: tuple[float, ...] = spec("1", kind="vector")
    rbf_base_width_min: float = spec("1", 0.0, lo_open=True)
    rbf_torque_scale: float = spec("N*m", 0.0, lo_open=True)
    rbf_speed_scale: float = spec("rad/s", 0.0, lo_open=True)
    lock_error: float = spec("rpm", 0.0, lo_open=True)
    torque_max: float = spec("N*m", 0.0, lo_open=True)
    omega_limit: float = spec("rad/s", 0.0, lo_open=True)
    domega_limit: float = spec("rad/s^2", 0.0, lo_open=True)
    fx_max_limit: float = spec("N", 0.0, lo_open=True)
    load_ff_gain: float = spec("1", 0.0, 1.5)
    load_model_limit: float = spec("N*m", 0.0, lo_open=True)
    bench_observer_torque_noise: float = spec("N*m", 0.0, 1000.0, lo_open=True)
    bench_observer_resync: float = spec("1", 1.0, 1e6)
    estimate_share: float = spec("1", 0.0, 1.0)
    yield_admittance: float = spec("rad/(N*m*s)", 0.0, 1.0)
    yield_share: float = spec("1", 0.0, 0.05)
    yield_speed_floor: float = spec("rad/s", 0.0, 1000.0, lo_open=True)
    # health of the SNPI-RBF's own state (snpi_rbf.health_index): the bounds of its terms,
    # beyond which the network is reset to Table III's values; finite (an infinite bound
    # would pass an inf) and >= 1e-6 (so the weight 1 / bound^2 is a normal float32)
    health_ki_max: float = spec("N*m/rad", 1e-6, 1e15)
    health_xi_max: float = spec("rad", 1e-6, 1e15)
    health_rbf_error_max: float = spec("1", 1e-6, 1e15)
    health_width_max: float = spec("1", 1e-6, 1e15)
    health_centre_max: float = spec("1", 1e-6, 1e15)


@dataclass(frozen=True)
class Baselines:
    smc_lambda: float = spec("1/s", 0.0)
    smc_gain: float = spec("N*m", 0.0)
    smc_boundary: float = spec("rad/s", 0.0, lo_open=True)
    smc_linear_gain: float = spec("N*m*s/rad", 0.0)


@dataclass(frozen=True)
class Driver:
    preview_time: float = spec("s", 0.0, 10.0, lo_open=True)
    understeer_gradient: float = spec("s^2/m", 0.0, 1.0, lo_open=True)
    steering_ratio: float = spec("1", 1.0, 40.0)
    speed_kp: float = spec("N*m*s/m", 0.0)
    speed_ti: float = spec("s", 0.0, lo_open=True)
    speed_td: float = spec("s", 0.0)
    integral_limit: float = spec("N*m", 0.0)
    steering_angle_max: float = spec("rad", 0.0, 1.5, lo_open=True)


@dataclass(frozen=True)
class Vcu:
    yaw_moment_gain: float = spec("N*m*s/rad", 0.0)
    slip_ratio_max: float = spec("1", 0.0, 1.0, lo_open=True)
    anti_slip_gain: float = spec("N*m", 0.0)


@dataclass(frozen=True)
class Scenarios:
    dlc_speed: float = spec("km/h", 0.0, 200.0, lo_open=True)
    dlc_duration: float = spec("s", 0.0, 600.0, lo_open=True)
    dlc_start: float = spec("m", 0.0)
    split_mu_low: float = spec("1", 0.0, 1.2, lo_open=True)
    split_mu_start: float = spec("m", 0.0)
    split_mu_end: float = spec("m", 0.0)
    split_mu_speed: float = spec("km/h", 0.0, 200.0, lo_open=True)
    split_mu_duration: float = spec("s", 0.0, 600.0, lo_open=True)
    split_mu_turn_start: float = spec("m", 0.0)
    split_mu_acceleration: float = spec("m/s^2", 0.0, 5.0)
    split_mu_acceleration_start: float = spec("s", 0.0)
    split_mu_acceleration_duration: float = spec("s", 0.0, 60.0)
    cycle_lane_change_start: float = spec("s", 0.0)
    cycle_lane_change_end: float = spec("s", 0.0)
    cycle_lane_offset: float = spec("m", 0.0, 10.0)
    cycle_phase: float = spec("s", 0.0, 195.0)
    cycle_lane_changes: int = spec("1", 1, 20, kind="int")
    cycle_lane_change_share: float = spec("1", 0.0, 1.0, lo_open=True)


@dataclass(frozen=True)
class Supervisor:
    overspeed_limit: float = spec("rad/s", 0.0, lo_open=True)
    encoder_step_max: float = spec("rad/s", 0.0, lo_open=True)
    frozen_speed_change: float = spec("rad/s", 0.0, lo_open=True)
    deviation_limit: float = spec("rad/s", 0.0, lo_open=True)
    deviation_time: float = spec("s", 0.0, 10.0)
    reference_timeout: float = spec("s", 0.0, 1.0)
    reference_step_max: float = spec("rad/s", 0.0, lo_open=True)
    tracking_limit: float = spec("N*m", 0.0, lo_open=True)
    tracking_time: float = spec("s", 0.0, 1.0)
    shaft_torque_trip: float = spec("N*m", 0.0, lo_open=True)
    controller_fault_time: float = spec("s", 0.0, 1.0)
    dut_torque_step_max: float = spec("N*m", 0.0, lo_open=True)
    enable_toggles_max: float = spec("1", 1.0, 1000.0)
    enable_toggle_window: float = spec("s", 0.0, 10.0, lo_open=True)
    lost_periods_max: float = spec("1", 1.0, 100.0)
    ramp_time: float = spec("s", 0.0, 1.0, lo_open=True)
    shaft_torque_rating: float = spec("N*m", 0.0, lo_open=True)


@dataclass(frozen=True)
class BenchConfig:
    """The whole validated bench configuration (one TOML file)."""
    vehicle: Vehicle
    tyre: Tyre
    driveline: Driveline
    bench: Bench
    controller: Controller
    baselines: Baselines
    driver: Driver
    vcu: Vcu
    scenarios: Scenarios
    supervisor: Supervisor
    source_text: str = field(default="", repr=False, compare=False)


SECTION_TYPES: dict[str, type] = {
    "vehicle": Vehicle, "tyre": Tyre, "driveline": Driveline, "bench": Bench,
    "controller": Controller, "baselines": Baselines, "driver": Driver, "vcu": Vcu,
    "scenarios": Scenarios, "supervisor": Supervisor,
}
