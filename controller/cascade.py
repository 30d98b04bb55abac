"""Python binding of the cascaded controller (``controller/include/rss6/cascade.h`` and the
trajectory, impedance and monitor layers) in ``build/lib/librss6ctl.so``, through ctypes.

:class:`CascadeController` is the same per-period step that ``CascadeController.fmu`` runs,
configured from a mapping of robot.toml's dotted keys (``models.params.load_robot()``
gives one) through the C settings table, so the FMU and Python share one configuration path. :class:`Impedance`
and :class:`Monitor` expose one layer each, for tests and analysis.

Units: poses ``[x, y, z, roll, pitch, yaw]`` in m and rad, torques in N m (drive torque on
the crank), wrenches generalised ``[F; E^T m]`` in N and N m (docs/conventions.md).
"""
from __future__ import annotations

import ctypes
import enum
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from controller.core import (ControllerCoreError, _Model, load_library, settings_from_robot,
                             settings_table)

_D6 = ctypes.c_double * 6
MAX_WAYPOINTS = 64
_MESSAGE_SIZE = 512


class CascadeError(ControllerCoreError):
    """Base class of the cascade's errors."""


class CascadeConfigurationError(CascadeError):
    """A controller setting is invalid; the message names it."""


class CascadeFault(CascadeError):
    """A step latched FAULT; ``status`` is the core's status name."""

    def __init__(self, message: str, status: str):
        super().__init__(message)
        self.status = status


class Mode(enum.IntEnum):
    """Force-monitor modes (``rss6_mode``)."""

    TRACKING = 0
    COLLISION_STOP = 1
    COMPLIANT = 2
    RECOVERING = 3
    FAULT = 4


class _Trajectory(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_int), ("start_pose", _D6),
                ("circle_amplitude_m", ctypes.c_double),
                ("angular_frequency_rad_s", ctypes.c_double),
                ("heave_amplitude_m", ctypes.c_double), ("blend_in_s", ctypes.c_double),
                ("target_pose", _D6), ("p2p_duration_s", ctypes.c_double),
                ("n_waypoints", ctypes.c_int),
                ("waypoint_time_s", ctypes.c_double * MAX_WAYPOINTS),
                ("waypoint_pose", _D6 * MAX_WAYPOINTS)]


class _Impedance(ctypes.Structure):
    _fields_ = [("mass", _D6), ("damping", _D6), ("stiffness", _D6),
                ("period_s", ctypes.c_double), ("phi", ((ctypes.c_double * 2) * 2) * 6),
                ("gamma", (ctypes.c_double * 2) * 6)]


class _ImpedanceState(ctypes.Structure):
    _fields_ = [("deviation", _D6), ("deviation_rate", _D6)]


_MONITOR_CONFIG_FIELDS = ("force_on_N", "force_off_N", "moment_on_Nm", "moment_off_Nm",
                          "detect_s", "collision_window_s", "release_s", "resume_s",
                          "startup_s", "period_s")


class _MonitorConfig(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in _MONITOR_CONFIG_FIELDS]


class _Monitor(ctypes.Structure):
    _fields_ = [("config", _MonitorConfig), ("detect_ticks", ctypes.c_long),
                ("window_ticks", ctypes.c_long), ("release_ticks", ctypes.c_long),
                ("resume_ticks", ctypes.c_long), ("startup_ticks", ctypes.c_long)]


class _MonitorState(ctypes.Structure):
    _fields_ = [("mode", ctypes.c_int), ("force_present", ctypes.c_int),
                ("present_ticks", ctypes.c_long), ("absent_ticks", ctypes.c_long),
                ("elapsed_ticks", ctypes.c_long)]


class _Friction(ctypes.Structure):
    _fields_ = [("coulomb_Nm", _D6), ("viscous_Nms", _D6),
                ("speed_scale_rad_s", ctypes.c_double)]


class _Config(ctypes.Structure):
    _fields_ = [("model", _Model), ("period_s", ctypes.c_double),
                ("torque_per_current_NmpA", _D6), ("torque_offset_Nm", _D6),
                ("filter_time_constant_s", ctypes.c_double),
                ("filter_alpha", ctypes.c_double), ("lead_s", ctypes.c_double),
                ("deflection_rad_per_Nm", ctypes.c_double),
                ("servo_integral_rate_per_s", ctypes.c_double),
                ("emf_damping_Nms", ctypes.c_double),
                ("recovery_tolerance_m", ctypes.c_double),
                ("recovery_tolerance_rad", ctypes.c_double),
                ("fk_tolerance_rad", ctypes.c_double),
                ("friction", _Friction), ("estimator", ctypes.c_int),
                ("observer_gain_per_s", ctypes.c_double),
                ("compliant_acceleration", ctypes.c_int),
                ("trajectory", _Trajectory), ("impedance", _Impedance),
                ("monitor", _Monitor)]


class _Input(ctypes.Structure):
    _fields_ = [("position_rad", _D6), ("velocity_rad_s", _D6), ("current_A", _D6),
                ("bus_ok", ctypes.c_int)]


_OUTPUT_ARRAYS = ("goal_position_rad", "wrench_est", "pose_cmd", "pose_measured",
                  "tau_expected_Nm", "tau_diff_Nm")


class _Output(ctypes.Structure):
    _fields_ = [("goal_position_rad", _D6), ("mode", ctypes.c_int), ("wrench_est", _D6),
                ("pose_cmd", _D6), ("pose_measured", _D6), ("tau_expected_Nm", _D6),
                ("tau_diff_Nm", _D6), ("clamped", ctypes.c_int), ("cond", ctypes.c_double),
                ("waiting", ctypes.c_int)]


_SIGNATURES = {
    "rss6_cascade_config_size": ([], ctypes.c_size_t),
    "rss6_cascade_size": ([], ctypes.c_size_t),
    "rss6_cascade_configure": ([ctypes.c_void_p, ctypes.c_void_p, ctypes.c_char_p,
                                ctypes.c_char_p, ctypes.c_char_p, ctypes.c_size_t],
                               ctypes.c_int),
    "rss6_cascade_reset": ([ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p], ctypes.c_int),
    "rss6_cascade_step": ([ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                           ctypes.c_void_p], ctypes.c_int),
    "rss6_trajectory_eval": ([ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p,
                              ctypes.c_void_p, ctypes.c_void_p], None),
    "rss6_impedance_init": ([ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                             ctypes.c_void_p, ctypes.c_double, ctypes.c_char_p,
                             ctypes.c_size_t], ctypes.c_int),
    "rss6_impedance_reset": ([ctypes.c_void_p], None),
    "rss6_impedance_step": ([ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p], None),
    "rss6_impedance_transition": ([ctypes.c_double, ctypes.c_double, ctypes.c_double,
                                   ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p], None),
    "rss6_monitor_init": ([ctypes.c_void_p, ctypes.c_void_p, ctypes.c_char_p,
                           ctypes.c_size_t], ctypes.c_int),
    "rss6_monitor_reset": ([ctypes.c_void_p], None),
    "rss6_monitor_update": ([ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                             ctypes.c_int], ctypes.c_int),
}

_LIB: ctypes.CDLL | None = None


def _library() -> ctypes.CDLL:
    global _LIB
    if _LIB is None:
        lib = load_library()
        for name, (arguments, result) in _SIGNATURES.items():
            function = getattr(lib, name)
            function.argtypes = arguments
            function.restype = result
        for name, mirror in (("rss6_cascade_config_size", _Config),):
            if getattr(lib, name)() != ctypes.sizeof(mirror):
                raise CascadeError(f"{name}: C and controller/cascade.py disagree on the "
                                   "struct layout; rebuild with `make setup`")
        _LIB = lib
    return _LIB


def _vector6(values, name: str) -> np.ndarray:
    array = np.asarray(values, dtype=float).reshape(-1)
    if array.shape != (6,):
        raise ValueError(f"{name}: expected 6 values, got shape {array.shape}")
    return array


class CascadeController:
    """The cascaded controller (monitor -> impedance -> feasibility -> IK) of one robot.

    Parameters
    ----------
    robot : mapping
        The nominal robot with its ``controller.*`` settings.
    waypoint_file : str or Path, optional
        CSV of waypoints (``t, x, y, z, roll, pitch, yaw``) for kind ``waypoints``.
    overrides : mapping, optional
        ``{"controller.impedance.mass": [...], ...}`` applied to the settings array after the
        robot (keys of :func:`settings_table`, values of the key's length).
    kind : str, optional
        Trajectory kind; ``controller.trajectory.kind`` of the robot when omitted.

    Raises
    ------
    CascadeConfigurationError
        A setting is invalid; the message names it.
    """

    def __init__(self, robot: Mapping[str, Any], waypoint_file: str | Path | None = None,
                 overrides: Mapping[str, object] | None = None, kind: str | None = None):
        self._lib = _library()
        self.settings = settings_from_robot(robot)
        index = {entry["key"]: entry for entry in settings_table()}
        for key, value in (overrides or {}).items():
            if key not in index:
                raise CascadeConfigurationError(f"{key}: not a controller setting")
            entry = index[key]
            self.settings[entry["index"]:entry["index"] + entry["count"]] = value
        self.kind = kind if kind is not None else robot["controller.trajectory.kind"]
        self.waypoint_file = str(waypoint_file) if waypoint_file is not None else ""
        self._config = _Config()
        message = ctypes.create_string_buffer(_MESSAGE_SIZE)
        if self._lib.rss6_cascade_configure(
                ctypes.byref(self._config), self.settings.ctypes.data_as(ctypes.c_void_p),
                self.kind.encode(), self.waypoint_file.encode(), message, _MESSAGE_SIZE):
            raise CascadeConfigurationError(message.value.decode())
        self._state = ctypes.create_string_buffer(self._lib.rss6_cascade_size())
        self.reset()

    @property
    def period_s(self) -> float:
        return self._config.period_s

    def reset(self) -> np.ndarray:
        """Back to the start pose in TRACKING; returns the start pose's goal crank angles."""
        goal = np.zeros(6)
        status = self._lib.rss6_cascade_reset(ctypes.byref(self._config), self._state,
                                              goal.ctypes.data_as(ctypes.c_void_p))
        if status != 0:
            name = self._lib.rss6_status_name(status).decode()
            raise CascadeConfigurationError(
                f"geometry.home_pose: the start pose is not feasible ({name})")
        return goal

    def step(self, position_rad, velocity_rad_s, current_A, bus_ok: bool = True) -> dict:
        """One control period.

        Parameters
        ----------
        position_rad, velocity_rad_s, current_A : array_like, shape (6,)
            Measured crank angles, rates and signed drive currents.
        bus_ok : bool
            False: the measurement is not valid this period (the monitor skips it).

        Returns
        -------
        dict
            ``goal_position_rad``, ``wrench_est``, ``pose_cmd``, ``pose_measured``,
            ``tau_expected_Nm``, ``tau_diff_Nm`` (arrays of 6), ``mode`` (:class:`Mode`),
            ``clamped`` (bool), ``cond`` (float), ``waiting`` (bool: no valid measurement
            yet, the start goals are held and the monitor has not started).

        Raises
        ------
        CascadeFault
            The step latched FAULT (non-finite input, FK failure); outputs are held.
        """
        measured = _Input(_D6(*_vector6(position_rad, "position_rad")),
                          _D6(*_vector6(velocity_rad_s, "velocity_rad_s")),
                          _D6(*_vector6(current_A, "current_A")), int(bool(bus_ok)))
        output = _Output()
        status = self._lib.rss6_cascade_step(ctypes.byref(self._config), self._state,
                                             ctypes.byref(measured), ctypes.byref(output))
        if status != 0:
            name = self._lib.rss6_status_name(status).decode()
            raise CascadeFault(f"cascade step latched FAULT: {name}", name)
        result = {name: np.array(getattr(output, name)) for name in _OUTPUT_ARRAYS}
        result.update(mode=Mode(output.mode), clamped=bool(output.clamped), cond=output.cond,
                      waiting=bool(output.waiting))
        return result

    def trajectory(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference pose, rate and acceleration of the configured trajectory at t_s."""
        arrays = [np.zeros(6) for _ in range(3)]
        self._lib.rss6_trajectory_eval(ctypes.byref(self._config.trajectory), float(t_s),
                                       *(a.ctypes.data_as(ctypes.c_void_p) for a in arrays))
        return tuple(arrays)

    def model(self) -> _Model:
        """The nominal C model the cascade built from its settings."""
        return self._config.model


def impedance_transition(mass: float, damping: float, stiffness: float,
                         t_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Phi (2, 2) and Gamma (2,) of one axis over t_s (``rss6_impedance_transition``)."""
    phi, gamma = np.zeros(4), np.zeros(2)
    _library().rss6_impedance_transition(mass, damping, stiffness, t_s,
                                         phi.ctypes.data_as(ctypes.c_void_p),
                                         gamma.ctypes.data_as(ctypes.c_void_p))
    return phi.reshape(2, 2), gamma


class Impedance:
    """The impedance layer alone: six independent M, D, K axes over a period.

    Raises
    ------
    CascadeConfigurationError
        M or K not positive, D negative or the period not positive (names the axis).
    """

    def __init__(self, mass, damping, stiffness, period_s: float):
        self._lib = _library()
        self._impedance = _Impedance()
        self._state = _ImpedanceState()
        message = ctypes.create_string_buffer(_MESSAGE_SIZE)
        arrays = [_D6(*_vector6(v, n)) for v, n in ((mass, "mass"), (damping, "damping"),
                                                    (stiffness, "stiffness"))]
        if self._lib.rss6_impedance_init(ctypes.byref(self._impedance), *arrays,
                                         float(period_s), message, _MESSAGE_SIZE):
            raise CascadeConfigurationError(message.value.decode())

    def reset(self) -> None:
        self._lib.rss6_impedance_reset(ctypes.byref(self._state))

    def step(self, wrench) -> tuple[np.ndarray, np.ndarray]:
        """Advance one period under ``wrench`` (6, held); returns (deviation, rate)."""
        self._lib.rss6_impedance_step(ctypes.byref(self._impedance), ctypes.byref(self._state),
                                      _D6(*_vector6(wrench, "wrench")))
        return np.array(self._state.deviation), np.array(self._state.deviation_rate)


class Monitor:
    """The force monitor's state machine alone.

    Parameters
    ----------
    robot : mapping
        Thresholds and durations from ``controller.monitor.*``, period from
        ``bus.control_period_s``.
    """

    def __init__(self, robot: Mapping[str, Any]):
        self._lib = _library()
        prefix = "controller.monitor."
        values = [robot[prefix + key] for key in (
            "force_threshold_on", "force_threshold_off", "moment_threshold_on",
            "moment_threshold_off", "detect_time", "collision_window", "release_time",
            "resume_time", "startup_time")] + [robot["bus.control_period_s"]]
        self._monitor = _Monitor()
        self._state = _MonitorState()
        message = ctypes.create_string_buffer(_MESSAGE_SIZE)
        if self._lib.rss6_monitor_init(ctypes.byref(self._monitor),
                                       ctypes.byref(_MonitorConfig(*values)), message,
                                       _MESSAGE_SIZE):
            raise CascadeConfigurationError(message.value.decode())
        self._lib.rss6_monitor_reset(ctypes.byref(self._state))

    def update(self, wrench, deviation_at_rest: bool = False) -> Mode:
        """One period with the wrench estimate (6); returns the new mode."""
        return Mode(self._lib.rss6_monitor_update(
            ctypes.byref(self._monitor), ctypes.byref(self._state),
            _D6(*_vector6(wrench, "wrench")), int(bool(deviation_at_rest))))
