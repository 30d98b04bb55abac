"""Python binding of the controller's C core (``build/lib/librss6ctl.so``) through ctypes.

:class:`ControllerCore` has the C core fill its model (``rss6_model``,
``controller/include/rss6/model.h``) from a mapping of robot.toml's dotted keys (the
controller's nominal copy; ``models.params.load_robot()`` gives one) through the settings
table, as the controller FMU does, and exposes the core functions on NumPy arrays. Every non-OK status of the core is raised as a subclass of
:class:`ControllerCoreError` whose message names the pose, leg and joint concerned.

Dimensions: pose y (6) ``[x, y, z, roll, pitch, yaw]`` in m and rad; spanning-tree
coordinates q (24); G (24, 6); torques in N m (drive torque on the crank); wrenches as the
generalised force conjugate to ẏ (docs/conventions.md).
"""
from __future__ import annotations

import ctypes
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

LIBRARY_PATH = Path(__file__).resolve().parent.parent / "build" / "lib" / "librss6ctl.so"
N_LEGS = 6
JOINT_NAMES = ("crank angle theta1", "elbow angle theta2", "rod tilt theta3",
               "platform-joint cone")


class ControllerCoreError(RuntimeError):
    """Base class of every error the controller core reports."""

    exit_status = 2     # the command line's status for bad input (rss6.cli)


class LibraryNotBuilt(ControllerCoreError):
    """The shared library is missing: run ``make setup``."""


class BadModel(ControllerCoreError):
    """The robot parameters are not valid for the C model."""


class NonFiniteInput(ControllerCoreError):
    """An input holds NaN or Inf."""


class UnreachablePose(ControllerCoreError):
    """A leg cannot close its loop at the pose."""


class JointLimitViolation(ControllerCoreError):
    """A joint (or a platform-joint cone) is outside its limits at the pose."""


class SingularConfiguration(ControllerCoreError):
    """Scaled G_u (or a leg's Jacobian) is near singular; ``cond`` holds the estimate."""

    def __init__(self, message: str, cond: float = math.inf):
        super().__init__(message)
        self.cond = cond


class NoConvergence(ControllerCoreError):
    """Forward kinematics did not converge."""


class NoState(ControllerCoreError):
    """A wrench was estimated before any pose was evaluated."""


_STATUS_ERRORS = {1: NonFiniteInput, 2: UnreachablePose, 3: JointLimitViolation,
                  4: SingularConfiguration, 5: NoConvergence, 6: BadModel, 7: NoState}

_JOINT_LIMIT_STATUS = 3
_Vec3 = ctypes.c_double * 3
_Mat3 = (ctypes.c_double * 3) * 3


class _Model(ctypes.Structure):
    """Mirror of ``rss6_model``, checked field by field against ``rss6_model_layout()``
    (names, offsets, sizes, element types) and in size against ``rss6_model_size()``."""

    _fields_ = [
        ("base_points_B", _Vec3 * N_LEGS),
        ("motor_frames_B", _Mat3 * N_LEGS),
        ("platform_anchors_P", _Vec3 * N_LEGS),
        ("crank_length_m", ctypes.c_double),
        ("rod_length_m", ctypes.c_double),
        ("elbow", ctypes.c_int),
        ("crank_angle_limits_rad", ctypes.c_double * 2),
        ("elbow_angle_limits_rad", ctypes.c_double * 2),
        ("rod_tilt_limits_rad", ctypes.c_double * 2),
        ("platform_joint_cone_rad", ctypes.c_double),
        ("singularity_cond_max", ctypes.c_double),
        ("characteristic_length_m", ctypes.c_double),
        ("platform_mass_kg", ctypes.c_double),
        ("platform_com_P_m", _Vec3),
        ("platform_inertia_P_kgm2", _Mat3),
        ("crank_mass_kg", ctypes.c_double),
        ("crank_com_along_m", ctypes.c_double),
        ("crank_inertia_kgm2", _Vec3),
        ("rod_mass_kg", ctypes.c_double),
        ("rod_com_along_m", ctypes.c_double),
        ("rod_inertia_axial_kgm2", ctypes.c_double),
        ("rod_inertia_transverse_kgm2", ctypes.c_double),
        ("rotor_inertia_reflected_kgm2", ctypes.c_double),
        ("gravity_B_mps2", _Vec3),
    ]


class _FieldLayout(ctypes.Structure):
    """Mirror of ``rss6_field_layout``."""

    _fields_ = [("name", ctypes.c_char_p), ("offset", ctypes.c_size_t),
                ("size", ctypes.c_size_t), ("type", ctypes.c_char)]


class _SettingSpec(ctypes.Structure):
    """Mirror of ``rss6_setting_spec``."""

    _fields_ = [("key", ctypes.c_char_p), ("index", ctypes.c_int), ("count", ctypes.c_int),
                ("is_integer", ctypes.c_int), ("unit", ctypes.c_char_p),
                ("description", ctypes.c_char_p)]


def _element_type(field_type) -> bytes:
    """The ctypes type code of an array field's elements (``b"d"``, ``b"i"``)."""
    while issubclass(field_type, ctypes.Array):
        field_type = field_type._type_
    return field_type._type_.encode()


def check_mirror(mirror: type[ctypes.Structure], layout, struct_name: str) -> None:
    """Raise :class:`ControllerCoreError` unless the ctypes ``mirror`` has the C struct's
    fields (``layout``: a pointer to ``rss6_field_layout`` entries ending in name NULL) in
    the same order, at the same offsets, of the same sizes and element types."""
    in_c = []
    while layout[len(in_c)].name is not None:
        entry = layout[len(in_c)]
        in_c.append((entry.name.decode(), entry.offset, entry.size, entry.type))
    in_python = [(name, getattr(mirror, name).offset, getattr(mirror, name).size,
                  _element_type(field_type)) for name, field_type in mirror._fields_]
    for c_field, python_field in zip(in_c + [None] * len(in_python),
                                     in_python + [None] * len(in_c)):
        if c_field != python_field:
            raise ControllerCoreError(
                f"{struct_name}: C has field {c_field} (name, offset, size, type) where "
                f"{mirror.__module__}.{mirror.__name__} has {python_field}; rebuild with "
                "`make setup`, or make the mirror follow the header")


class _ForceMonitorResult(ctypes.Structure):
    """Mirror of ``rss6_force_monitor_result``."""

    _fields_ = [
        ("pose", ctypes.c_double * 6),
        ("pose_rate", ctypes.c_double * 6),
        ("u", ctypes.c_double * 6),
        ("tau_diff", ctypes.c_double * 6),
        ("wrench", ctypes.c_double * 6),
        ("cond", ctypes.c_double),
        ("fk_iterations", ctypes.c_int),
    ]


_DOUBLES = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
_SIGNATURES = {
    "rss6_ik": [_DOUBLES, _DOUBLES],
    "rss6_loop_jacobian": [_DOUBLES, _DOUBLES, _DOUBLES, _DOUBLES],
    "rss6_check_pose": [_DOUBLES, ctypes.POINTER(ctypes.c_double)],
    "rss6_forward_kinematics": [_DOUBLES, _DOUBLES, _DOUBLES],
    "rss6_rnea": [_DOUBLES, _DOUBLES, _DOUBLES, _DOUBLES],
    "rss6_expected_torques": [_DOUBLES, _DOUBLES, _DOUBLES, _DOUBLES,
                              ctypes.POINTER(ctypes.c_double)],
    "rss6_estimate_wrench": [_DOUBLES, _DOUBLES, _DOUBLES],
    "rss6_inertia_wrench": [_DOUBLES, _DOUBLES],
    "rss6_force_monitor": [_DOUBLES, _DOUBLES, _DOUBLES, _DOUBLES, _DOUBLES,
                           ctypes.c_void_p, ctypes.POINTER(_ForceMonitorResult)],
}


def load_library() -> ctypes.CDLL:
    """Load ``librss6ctl.so`` with every core function's signature declared.

    Raises
    ------
    LibraryNotBuilt
        The library has not been built.
    """
    if not LIBRARY_PATH.exists():
        raise LibraryNotBuilt(f"{LIBRARY_PATH} not found: run `make setup` to build the "
                              "controller core")
    lib = ctypes.CDLL(str(LIBRARY_PATH))
    for name, arguments in _SIGNATURES.items():
        function = getattr(lib, name)
        function.argtypes = [ctypes.c_void_p, ctypes.c_void_p, *arguments]
        function.restype = ctypes.c_int
    lib.rss6_status_name.argtypes = [ctypes.c_int]
    lib.rss6_status_name.restype = ctypes.c_char_p
    lib.rss6_model_check.argtypes = [ctypes.c_void_p]
    lib.rss6_model_check.restype = ctypes.c_int
    lib.rss6_data_init.argtypes = [ctypes.c_void_p]
    lib.rss6_data_init.restype = None
    lib.rss6_data_failure.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_int),
                                      ctypes.POINTER(ctypes.c_int)]
    lib.rss6_data_failure.restype = None
    lib.rss6_cascade_settings_table.argtypes = []
    lib.rss6_cascade_settings_table.restype = ctypes.POINTER(_SettingSpec)
    lib.rss6_cascade_settings_count.argtypes = []
    lib.rss6_cascade_settings_count.restype = ctypes.c_int
    lib.rss6_cascade_model.argtypes = [ctypes.c_void_p, _DOUBLES]
    lib.rss6_cascade_model.restype = None
    lib.rss6_model_layout.argtypes = []
    lib.rss6_model_layout.restype = ctypes.POINTER(_FieldLayout)
    for name in ("rss6_model_size", "rss6_data_size"):
        getattr(lib, name).argtypes = []
        getattr(lib, name).restype = ctypes.c_size_t
    if lib.rss6_model_size() != ctypes.sizeof(_Model):
        raise ControllerCoreError(
            f"{LIBRARY_PATH}: rss6_model is {lib.rss6_model_size()} bytes in C but "
            f"{ctypes.sizeof(_Model)} in controller/core.py; rebuild with `make setup`")
    check_mirror(_Model, lib.rss6_model_layout(), "rss6_model")
    return lib


def settings_table() -> list[dict]:
    """The C settings table (``rss6_cascade_settings_table``): one dict per robot.toml key
    (key, index, count, is_integer, units (list, one per element), description)."""
    table = load_library().rss6_cascade_settings_table()
    entries = []
    row = 0
    while table[row].key is not None:
        spec = table[row]
        units = spec.unit.decode().split(",")
        entries.append({"key": spec.key.decode(), "index": spec.index, "count": spec.count,
                        "is_integer": bool(spec.is_integer),
                        "units": units * spec.count if len(units) == 1 else units,
                        "description": spec.description.decode()})
        row += 1
    return entries


def settings_from_robot(robot: Mapping[str, Any]) -> np.ndarray:
    """The flat settings array (``rss6_cascade_settings_count()`` doubles) of a robot."""
    settings = np.zeros(load_library().rss6_cascade_settings_count())
    for entry in settings_table():
        values = np.atleast_1d(np.asarray(robot[entry["key"]], dtype=float))
        settings[entry["index"]:entry["index"] + entry["count"]] = values
    return settings


def model_from_robot(robot: Mapping[str, Any], include_rotor_inertia: bool = True) -> _Model:
    """The C model of a robot, filled by the C core from the robot's settings array
    (``rss6_cascade_model``: the one path from robot.toml to ``rss6_model``, the controller
    FMU's too).

    Parameters
    ----------
    robot : mapping
        The controller's nominal robot: robot.toml's dotted keys to values.
    include_rotor_inertia : bool
        Add the reflected rotor inertia N² J_rotor to each crank joint.
    """
    settings = settings_from_robot(robot)
    if not include_rotor_inertia:
        rotor = next(e for e in settings_table() if e["key"] == "motor.rotor_inertia")
        settings[rotor["index"]] = 0.0
    model = _Model()
    load_library().rss6_cascade_model(ctypes.byref(model), settings)
    return model


def _vector(values, size: int, name: str) -> np.ndarray:
    array = np.ascontiguousarray(values, dtype=np.float64)
    if array.shape != (size,):
        raise ValueError(f"{name}: expected shape ({size},), got {array.shape}")
    return array


class ControllerCore:
    """The controller's C core on one robot model, with its own workspace.

    Parameters
    ----------
    robot : mapping
        Nominal robot parameters: robot.toml's dotted keys (``models.params.load_robot()``).
    include_rotor_inertia : bool, optional
        Model the reflected rotor inertia at each crank (default True).

    Raises
    ------
    LibraryNotBuilt
        ``build/lib/librss6ctl.so`` is missing.
    BadModel
        The parameters are not valid for the C model.
    """

    def __init__(self, robot: Mapping[str, Any], include_rotor_inertia: bool = True):
        self._lib = load_library()
        self.robot = robot
        self._model = model_from_robot(robot, include_rotor_inertia)
        if self._lib.rss6_model_check(ctypes.byref(self._model)) != 0:
            raise BadModel(f"robot parameters from {getattr(robot, 'source', 'the mapping')} are not valid for the C "
                           "controller model (lengths, masses, limits, inertias, motor frames)")
        self._data = ctypes.create_string_buffer(self._lib.rss6_data_size())
        self._lib.rss6_data_init(self._data)

    def _call(self, name: str, *arguments, context: tuple[tuple[str, np.ndarray], ...],
              cond: ctypes.c_double | None = None, accept: tuple[int, ...] = ()) -> None:
        """Call a core function on the model and workspace; raise its status as an error
        unless it is OK or one of ``accept``. ``context``: (label, array) pairs the message
        names, formatted only on failure."""
        status = getattr(self._lib, name)(ctypes.byref(self._model), self._data, *arguments)
        if status == 0 or status in accept:
            return
        leg, joint = ctypes.c_int(), ctypes.c_int()
        self._lib.rss6_data_failure(self._data, ctypes.byref(leg), ctypes.byref(joint))
        where = ", ".join(f"{label} " + np.array2string(values, precision=6, separator=", ")
                              for label, values in context)
        message = f"{name}: {self._lib.rss6_status_name(status).decode()} at {where}"
        if leg.value >= 0:
            message += f", leg {leg.value + 1}"
            if joint.value >= 0:
                message += f" ({JOINT_NAMES[joint.value]})"
        error = _STATUS_ERRORS.get(status, ControllerCoreError)
        if error is SingularConfiguration:
            value = math.inf if cond is None else cond.value
            if cond is not None:
                message += (f", cond(scaled G_u) = {value:.4g} > singularity_cond_max "
                            f"{self._model.singularity_cond_max:g}")
            raise SingularConfiguration(message, value)
        raise error(message)

    def ik(self, pose, check_limits: bool = True) -> np.ndarray:
        """Spanning-tree coordinates q = γ(y) (24).

        Parameters
        ----------
        pose : array_like, shape (6,)
        check_limits : bool
            Raise :class:`JointLimitViolation` when a joint is outside its limits (default);
            with False the closed-form solution is returned anyway.
        """
        pose = _vector(pose, 6, "pose")
        q = np.empty(24)
        self._call("rss6_ik", pose, q, context=(("pose", pose),),
                   accept=() if check_limits else (_JOINT_LIMIT_STATUS,))
        return q

    def loop_jacobian(self, pose, pose_rate) -> tuple[np.ndarray, np.ndarray]:
        """G = ∂γ/∂y (24, 6) and g = Ġ ẏ (24) at the pose."""
        pose = _vector(pose, 6, "pose")
        pose_rate = _vector(pose_rate, 6, "pose_rate")
        G = np.empty((24, 6))
        g = np.empty(24)
        self._call("rss6_loop_jacobian", pose, pose_rate, G, g,
                   context=(("pose", pose),))
        return G, g

    def check_pose(self, pose) -> float:
        """Condition number of scaled G_u at a feasible pose; raises if infeasible."""
        pose = _vector(pose, 6, "pose")
        cond = ctypes.c_double(math.inf)
        self._call("rss6_check_pose", pose, ctypes.byref(cond),
                   context=(("pose", pose),), cond=cond)
        return cond.value

    def forward_kinematics(self, crank_angles, pose_guess) -> np.ndarray:
        """The pose whose crank angles are ``crank_angles`` (6, rad), Newton from the guess."""
        crank_angles = _vector(crank_angles, 6, "crank_angles")
        pose_guess = _vector(pose_guess, 6, "pose_guess")
        pose = np.empty(6)
        self._call("rss6_forward_kinematics", crank_angles, pose_guess, pose,
                   context=(("crank angles", crank_angles), ("pose guess", pose_guess)))
        return pose

    def rnea(self, q, qd, qdd) -> np.ndarray:
        """Inverse dynamics on the spanning tree: τ_ID (24) for q, q̇, q̈ (24 each)."""
        q, qd, qdd = (_vector(v, 24, n) for v, n in ((q, "q"), (qd, "qd"), (qdd, "qdd")))
        tau = np.empty(24)
        self._call("rss6_rnea", q, qd, qdd, tau, context=(("q", q),))
        return tau

    def expected_torques(self, pose, pose_rate, pose_acc) -> tuple[np.ndarray, float]:
        """Drive torques u (6, N m) without external load, and cond of scaled G_u."""
        pose = _vector(pose, 6, "pose")
        pose_rate = _vector(pose_rate, 6, "pose_rate")
        pose_acc = _vector(pose_acc, 6, "pose_acc")
        u = np.empty(6)
        cond = ctypes.c_double(math.inf)
        self._call("rss6_expected_torques", pose, pose_rate, pose_acc, u, ctypes.byref(cond),
                   context=(("pose", pose),), cond=cond)
        return u, cond.value

    def estimate_wrench(self, tau_actual, u, pose=None) -> np.ndarray:
        """External wrench w_e = G_u^T (u − τ_actual) (6: N, N m; conjugate to ẏ).

        G_u is taken at ``pose`` if given, else at the pose of the last ``loop_jacobian``,
        ``check_pose``, ``expected_torques``, ``forward_kinematics`` or ``force_monitor``
        (an ``ik`` call in between discards it: :class:`NoState`).
        """
        tau_actual = _vector(tau_actual, 6, "tau_actual")
        u = _vector(u, 6, "u")
        if pose is not None:
            self._evaluate_jacobian(_vector(pose, 6, "pose"))
        w = np.empty(6)
        self._call("rss6_estimate_wrench", tau_actual, u, w,
                   context=(("tau_actual", tau_actual), ("u", u)))
        return w

    def inertia_wrench(self, pose, pose_acc) -> np.ndarray:
        """M(y) ÿ (6: N, N m; conjugate to ẏ): the task-space inertia at ``pose`` applied to
        a pose acceleration (``rss6_inertia_wrench``)."""
        pose, pose_acc = _vector(pose, 6, "pose"), _vector(pose_acc, 6, "pose_acc")
        self._evaluate_jacobian(pose)
        w = np.empty(6)
        self._call("rss6_inertia_wrench", pose_acc, w, context=(("pose", pose),))
        return w

    def _evaluate_jacobian(self, pose: np.ndarray) -> None:
        """Evaluate G (and G_u) at a reachable pose, joint limits not checked."""
        self._call("rss6_loop_jacobian", pose, np.zeros(6), np.empty((24, 6)), np.empty(24),
                   context=(("pose", pose),))

    def force_monitor(self, crank_angles, crank_rates, pose_acc, tau_actual,
                      pose_guess) -> dict:
        """One force-monitor evaluation for a measured state (rigid-body expected torques:
        the cascade adds the drives' friction, ``controller.friction``).

        Returns
        -------
        dict
            ``pose``, ``pose_rate``, ``u``, ``tau_diff``, ``wrench`` (arrays of 6), ``cond``
            (float), ``fk_iterations`` (int).
        """
        arrays = [_vector(v, 6, n) for v, n in (
            (crank_angles, "crank_angles"), (crank_rates, "crank_rates"),
            (pose_acc, "pose_acc"), (tau_actual, "tau_actual"), (pose_guess, "pose_guess"))]
        result = _ForceMonitorResult()
        self._call("rss6_force_monitor", *arrays, None, ctypes.byref(result),
                   context=(("crank angles", arrays[0]),))
        figures = {name: np.array(getattr(result, name))
                   for name in ("pose", "pose_rate", "u", "tau_diff", "wrench")}
        figures["cond"] = result.cond
        figures["fk_iterations"] = result.fk_iterations
        return figures
