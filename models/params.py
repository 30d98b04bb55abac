"""Robot parameter file: load, validate, derive the per-leg geometry.

The TOML file (``models/robot.toml`` by default) is the single source of truth for geometry,
inertias, motor constants, servo gains and bus settings. :func:`load_robot` validates every
key against :data:`SCHEMA` (type, shape, bounds) and raises :class:`ParameterError` naming
the offending key. Frames and signs: ``docs/conventions.md``.

This module is pure Python + NumPy: it imports neither exudyn nor fmpy.
"""
from __future__ import annotations

import copy
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

DEFAULT_ROBOT_FILE = Path(__file__).with_name("robot.toml")
N_LEGS = 6


class ParameterError(ValueError):
    """A parameter file or override is malformed; the message names the key."""

    exit_status = 2     # the command line's status for bad input (rss6.cli)


# key -> (kind, shape, lower, upper). kind: "float", "int", "str".
# Every key of robot.toml is listed here; a component adding keys adds them here too.
# shape: () scalar or (n,) list. Bounds are inclusive; None means unbounded.
SCHEMA: dict[str, tuple[str, tuple[int, ...], Any, Any]] = {
    "geometry.pair_azimuth_deg": ("float", (3,), -360.0, 360.0),
    "geometry.pair_radius": ("float", (), 1e-3, 2.0),
    "geometry.motor_half_spacing": ("float", (), 0.0, 1.0),
    "geometry.motor_height": ("float", (), -1.0, 1.0),
    "geometry.platform_anchor_radius": ("float", (), 1e-3, 2.0),
    "geometry.platform_anchor_split_deg": ("float", (), 0.0, 60.0),
    "geometry.crank_length": ("float", (), 1e-3, 2.0),
    "geometry.rod_length": ("float", (), 1e-3, 2.0),
    "geometry.elbow": ("int", (), -1, 1),
    "geometry.home_pose": ("float", (6,), -10.0, 10.0),
    "geometry.characteristic_length": ("float", (), 1e-3, 2.0),
    "workspace.cylinder_diameter": ("float", (), 0.0, 2.0),
    "workspace.cylinder_height": ("float", (), 0.0, 2.0),
    "workspace.max_cond_Gu": ("float", (), 1.0, 1e6),
    "limits.crank_angle_deg": ("float", (2,), -180.0, 180.0),
    "limits.elbow_angle_deg": ("float", (2,), -180.0, 180.0),
    "limits.rod_tilt_deg": ("float", (2,), -90.0, 90.0),
    "limits.platform_joint_cone_deg": ("float", (), 0.0, 90.0),
    "limits.singularity_cond_max": ("float", (), 1.0, 1e9),
    "inertia.platform.mass": ("float", (), 1e-6, 100.0),
    "inertia.platform.com": ("float", (3,), -1.0, 1.0),
    "inertia.platform.inertia": ("float", (6,), -10.0, 10.0),
    "inertia.crank.mass": ("float", (), 1e-6, 100.0),
    "inertia.crank.com_along": ("float", (), -2.0, 2.0),
    "inertia.crank.inertia": ("float", (3,), 0.0, 10.0),
    "inertia.rod.mass": ("float", (), 1e-6, 100.0),
    "inertia.rod.com_along": ("float", (), -2.0, 2.0),
    "inertia.rod.inertia_axial": ("float", (), 0.0, 10.0),
    "inertia.rod.inertia_transverse": ("float", (), 0.0, 10.0),
    "gravity.vector": ("float", (3,), -100.0, 100.0),
    "motor.gear_ratio": ("float", (), 1.0, 1e4),
    "motor.supply_voltage": ("float", (), 0.1, 100.0),
    "motor.resistance": ("float", (), 1e-3, 1e3),
    "motor.torque_constant": ("float", (), 1e-6, 10.0),
    "motor.gear_efficiency": ("float", (), 0.01, 1.0),
    "motor.rotor_inertia": ("float", (), 0.0, 1.0),
    "motor.current_limit": ("float", (), 1e-3, 100.0),
    "motor.coulomb_friction": ("float", (), 0.0, 100.0),
    "motor.viscous_friction": ("float", (), 0.0, 100.0),
    "servo.ids": ("int", (6,), 0, 252),
    "servo.zero_offset_ticks": ("int", (6,), 0, 4095),
    "servo.direction": ("int", (6,), -1, 1),
    "servo.ticks_per_rev": ("int", (), 1, 1 << 20),
    "servo.pid_rate_hz": ("float", (), 1.0, 1e6),
    "servo.pwm_full_scale": ("float", (), 1.0, 1e6),
    "servo.p_gain_register": ("int", (), 0, 254),
    "servo.i_gain_register": ("int", (), 0, 254),
    "servo.d_gain_register": ("int", (), 0, 254),
    "servo.speed_unit_rpm": ("float", (), 1e-6, 10.0),
    "servo.load_unit_fraction": ("float", (), 1e-6, 1.0),
    "servo.current_unit_A": ("float", (), 1e-6, 1.0),
    "bus.baud_rate_bps": ("int", (), 1200, 10_500_000),
    "bus.return_delay_s": ("float", (), 0.0, 0.000508),
    "bus.read_mode": ("str", (), ("bulk", "read"), None),
    "bus.control_period_s": ("float", (), 1e-5, 1.0),
    "bus.reply_timeout_s": ("float", (), 1e-6, 1.0),
    "bus.failure_limit": ("int", (), 1, 1_000_000),
    "bus.fault_loss_rate": ("float", (), 0.0, 1.0),
    "bus.fault_corrupt_rate": ("float", (), 0.0, 1.0),
    "bus.fault_timeout_rate": ("float", (), 0.0, 1.0),
    "bus.fault_seed": ("int", (), 0, 2**31 - 1),
    "controller.torque_per_current": ("float", (6,), -100.0, 100.0),
    "controller.torque_offset": ("float", (6,), -100.0, 100.0),
    "controller.deflection_compensation": ("float", (), 0.0, 2.0),
    "controller.impedance.mass": ("float", (6,), 1e-9, 1e6),
    "controller.impedance.damping": ("float", (6,), 0.0, 1e9),
    "controller.impedance.stiffness": ("float", (6,), 1e-9, 1e9),
    "controller.monitor.force_threshold_on": ("float", (), 1e-9, 1e6),
    "controller.monitor.force_threshold_off": ("float", (), 1e-9, 1e6),
    "controller.monitor.moment_threshold_on": ("float", (), 1e-9, 1e6),
    "controller.monitor.moment_threshold_off": ("float", (), 1e-9, 1e6),
    "controller.monitor.detect_time": ("float", (), 0.0, 10.0),
    "controller.monitor.collision_window": ("float", (), 0.0, 10.0),
    "controller.monitor.release_time": ("float", (), 0.0, 10.0),
    "controller.monitor.resume_time": ("float", (), 0.0, 1e3),
    "controller.monitor.startup_time": ("float", (), 0.0, 1e3),
    "controller.monitor.recovery_tolerance_position": ("float", (), 1e-9, 1.0),
    "controller.monitor.recovery_tolerance_angle": ("float", (), 1e-9, 1.0),
    "controller.trajectory.kind": ("str", (), ("hold", "circle", "heave", "p2p", "waypoints"), None),
    "controller.trajectory.lead_time": ("float", (), 0.0, 1.0),
    "controller.trajectory.circle_amplitude": ("float", (), 0.0, 1.0),
    "controller.trajectory.angular_frequency": ("float", (), -1e3, 1e3),
    "controller.trajectory.heave_amplitude": ("float", (), 0.0, 1.0),
    "controller.trajectory.blend_in_time": ("float", (), 0.0, 1e3),
    "controller.trajectory.p2p_target": ("float", (6,), -10.0, 10.0),
    "controller.trajectory.p2p_duration": ("float", (), 1e-6, 1e4),
    "controller.filter.current_time_constant": ("float", (), 0.0, 10.0),
    "controller.friction.coulomb": ("float", (6,), 0.0, 100.0),
    "controller.friction.viscous": ("float", (6,), 0.0, 100.0),
    "controller.friction.speed_scale": ("float", (), 1e-9, 100.0),
    "controller.estimator.method": ("int", (), 0, 1),
    "controller.estimator.observer_gain": ("float", (), 1e-9, 1e6),
    "controller.estimator.compliant_acceleration": ("int", (), 0, 1),
    "plant.current_noise_A": ("float", (), 0.0, 1.0),
    "plant.noise_seed": ("int", (), 0, 2**31 - 1),
}


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}`` (tables to dotted keys)."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, dotted + "."))
        else:
            flat[dotted] = value
    return flat


def _set_dotted(tree: dict[str, Any], dotted: str, value: Any) -> None:
    *parents, leaf = dotted.split(".")
    node = tree
    for part in parents:
        child = node.get(part)
        if not isinstance(child, dict):
            raise ParameterError(f"{dotted}: no such parameter section '{part}'")
        node = child
    if leaf not in node:
        raise ParameterError(f"{dotted}: no such parameter")
    node[leaf] = value


def _check_value(key: str, value: Any, spec: tuple[str, tuple[int, ...], Any, Any]) -> None:
    kind, shape, lower, upper = spec
    if kind == "str":
        if not isinstance(value, str) or value not in lower:
            raise ParameterError(f"{key}: must be one of {list(lower)}, got {value!r}")
        return
    items = value if shape else [value]
    if shape and (not isinstance(value, list) or len(value) != shape[0]):
        raise ParameterError(f"{key}: must be a list of {shape[0]} {kind}s, got {value!r}")
    for item in items:
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise ParameterError(f"{key}: must hold {kind}s, got {item!r}")
        if kind == "int" and not float(item).is_integer():
            raise ParameterError(f"{key}: must hold whole numbers, got {item!r}")
        if not math.isfinite(item):
            raise ParameterError(f"{key}: must be finite, got {item!r}")
        if (lower is not None and item < lower) or (upper is not None and item > upper):
            raise ParameterError(f"{key}: {item!r} is outside [{lower}, {upper}]")


def check_parameter(name: str, value: Any) -> None:
    """Check one parameter, ``key`` or one element ``key[i]`` (1-based) of a list key,
    against :data:`SCHEMA` (type, shape, bounds; not the relations between keys): what a
    component named after robot.toml keys (the controller FMU) is given one by one.

    Raises
    ------
    ParameterError
        Naming the parameter and what is expected.
    """
    key, bracket, index = name.partition("[")
    if key not in SCHEMA:
        raise ParameterError(f"{name}: no such parameter")
    kind, shape, lower, upper = SCHEMA[key]
    if not bracket:
        _check_value(key, value, SCHEMA[key])
        return
    if not (shape and index.endswith("]") and index[:-1].isdigit()
            and 1 <= int(index[:-1]) <= shape[0]):
        raise ParameterError(f"{name}: {key} has no such element")
    _check_value(name, value, (kind, (), lower, upper))


def parse_overrides(text: str) -> dict:
    """``'{"a.b": 1}'`` (JSON) or ``'a.b=1; c.d=[1, 2]'`` to a dict of dotted keys.

    Raises
    ------
    ParameterError
        The text is neither, naming the offending part.
    """
    text = text.strip()
    if not text:
        return {}
    if text.startswith("{"):
        try:
            parsed = json.loads(text)
        except json.JSONDecodeError as error:
            raise ParameterError(f"robot_overrides: not valid JSON: {error}") from None
        if not isinstance(parsed, dict):
            raise ParameterError("robot_overrides: JSON must be an object of dotted keys")
        return parsed
    overrides = {}
    for item in filter(None, (part.strip() for part in text.split(";"))):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ParameterError(f"robot_overrides: '{item}' is not key=value")
        try:
            overrides[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            overrides[key.strip()] = value.strip()
    return overrides


def _check_relations(flat: Mapping[str, Any]) -> None:
    for key in ("limits.crank_angle_deg", "limits.elbow_angle_deg", "limits.rod_tilt_deg"):
        low, high = flat[key]
        if not low < high:
            raise ParameterError(f"{key}: lower bound {low} must be below upper bound {high}")
    if flat["geometry.elbow"] == 0:
        raise ParameterError("geometry.elbow: must be +1 or -1, got 0")
    if 0 in flat["servo.direction"]:
        raise ParameterError("servo.direction: each entry must be +1 or -1, got 0")
    if len(set(flat["servo.ids"])) != N_LEGS:
        raise ParameterError(f"servo.ids: must be six distinct IDs, got {flat['servo.ids']}")
    ixx, iyy, izz, ixy, ixz, iyz = flat["inertia.platform.inertia"]
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    eigenvalues = np.linalg.eigvalsh(tensor)
    # A flat plate (the nominal platform) sits on the triangle inequality's edge, so the
    # edge is judged to a millionth: rounding of a fitted or rewritten tensor is not a
    # physical violation.
    if eigenvalues[0] <= 0.0 or eigenvalues[2] > (eigenvalues[0] + eigenvalues[1]) * (1.0 + 1e-6):
        raise ParameterError(
            "inertia.platform.inertia: not a physical inertia tensor (positive definite, "
            f"triangle inequality), principal moments {eigenvalues.tolist()}")


@dataclass(frozen=True)
class RobotParams:
    """A validated robot: the raw parameter tree plus derived per-leg geometry.

    Attributes
    ----------
    values : dict
        Flat mapping ``"section.key" -> value`` of every parameter (SI unless named).
    base_points_B : ndarray, shape (6, 3)
        Motor points b_i in the base frame, m.
    motor_frames_B : ndarray, shape (6, 3, 3)
        Columns x_m, y_m, z_m of each motor frame in the base frame.
    platform_anchors_P : ndarray, shape (6, 3)
        Platform-side joint centres a_i in the platform frame, m.
    source : Path or None
        The file it was read from.
    """

    values: dict[str, Any]
    base_points_B: np.ndarray
    motor_frames_B: np.ndarray
    platform_anchors_P: np.ndarray
    source: Path | None = None

    def __getitem__(self, dotted_key: str) -> Any:
        try:
            return self.values[dotted_key]
        except KeyError:
            raise ParameterError(f"{dotted_key}: no such parameter") from None

    def array(self, dotted_key: str) -> np.ndarray:
        """The parameter as a float array (lists) or 0-d array (scalars)."""
        return np.asarray(self[dotted_key], dtype=float)

    @property
    def home_pose(self) -> np.ndarray:
        return self.array("geometry.home_pose")


def derive_leg_geometry(flat: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Motor points, motor frames and platform anchors from the design parameters.

    Returns ``(base_points_B (6,3), motor_frames_B (6,3,3), platform_anchors_P (6,3))``;
    see docs/conventions.md, section Legs.
    """
    base_points = np.zeros((N_LEGS, 3))
    motor_frames = np.zeros((N_LEGS, 3, 3))
    anchors = np.zeros((N_LEGS, 3))
    split = math.radians(flat["geometry.platform_anchor_split_deg"])
    for leg in range(N_LEGS):
        azimuth = math.radians(flat["geometry.pair_azimuth_deg"][leg // 2])
        side = -1.0 if leg % 2 == 0 else 1.0
        radial = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
        tangent = np.array([-math.sin(azimuth), math.cos(azimuth), 0.0])
        up = np.array([0.0, 0.0, 1.0])
        base_points[leg] = (flat["geometry.pair_radius"] * radial
                            + side * flat["geometry.motor_half_spacing"] * tangent
                            + flat["geometry.motor_height"] * up)
        motor_frames[leg] = np.column_stack([radial, tangent, up])
        anchor_azimuth = azimuth + side * split
        anchors[leg] = flat["geometry.platform_anchor_radius"] * np.array(
            [math.cos(anchor_azimuth), math.sin(anchor_azimuth), 0.0])
    return base_points, motor_frames, anchors


def load_robot(path: str | Path | None = None,
               overrides: Mapping[str, Any] | None = None) -> RobotParams:
    """Read, override, validate and derive a robot parameter file.

    Parameters
    ----------
    path : str or Path, optional
        TOML file; ``models/robot.toml`` when omitted.
    overrides : mapping, optional
        ``{"inertia.platform.mass": 0.4, ...}``: dotted keys that must already exist.

    Returns
    -------
    RobotParams

    Raises
    ------
    ParameterError
        The file is missing or not TOML, a key is missing, unknown, of the wrong type or
        shape, out of bounds, or inconsistent with another; the message names the key.
    """
    source = Path(path) if path is not None else DEFAULT_ROBOT_FILE
    try:
        with open(source, "rb") as handle:
            tree = tomllib.load(handle)
    except FileNotFoundError:
        raise ParameterError(f"{source}: parameter file not found") from None
    except tomllib.TOMLDecodeError as error:
        raise ParameterError(f"{source}: not valid TOML: {error}") from None
    tree = copy.deepcopy(tree)
    try:
        for dotted, value in (overrides or {}).items():
            _set_dotted(tree, dotted, value)
        flat = flatten(tree)
        for key in SCHEMA:
            if key not in flat:
                raise ParameterError(f"{key}: missing")
        for key, value in flat.items():
            if key in SCHEMA:
                _check_value(key, value, SCHEMA[key])
            else:
                raise ParameterError(f"{key}: unknown parameter")
        _check_relations(flat)
    except ParameterError as error:   # name the file (and whether an override did it)
        where = f"{source}{' with overrides' if overrides else ''}"
        raise ParameterError(f"{where}: {error}") from None
    base_points, motor_frames, anchors = derive_leg_geometry(flat)
    return RobotParams(values=flat, base_points_B=base_points, motor_frames_B=motor_frames,
                       platform_anchors_P=anchors, source=source)

