"""Rss6Plant.fmu's Python side: the Exudyn 6-RSS plant (``models.plant``) behind the FMU's C
binary (``fmus/plant/plant_fmu.c``).

The binary keeps every variable in C arrays (getters and setters never enter Python) and
calls Python only to start the plant (fmi2ExitInitializationMode), to step it (fmi2DoStep),
to compute an output group on its first read after a step, and to drop it. This module is
plumbing only: the variable table (one row per FMI array, the single source of the model
description, the C header and the layout below) and :class:`PlantSlave`, which reads
parameters and inputs from the C arrays and writes outputs into them. It travels inside the
FMU (``resources/python/``) with the project modules it imports, loaded by
``fmu_loader.py`` so that it never mixes with another copy of them in the same process.

FMI 2.0 has units only on Real variables; Integer registers carry their unit in the
description.
"""
from __future__ import annotations

import json

import numpy as np

from models import mx64
from models.params import load_robot
from models.plant import Obstacle, Rss6PlantSim, crank_angles

# (base name, causality, size, FMI type, unit per element or one unit, description);
# unit None for Integer. Value references: Real 1.., Integer 1001.., String 2001.., in order.
VARIABLES = [
    ("substeps", "parameter", 1, "Integer", None, "Exudyn steps per communication step [1]"),
    ("obstacle_kind", "parameter", 1, "Integer", None,
     "obstacle: 0 none, 1 plane, 2 sphere [1]"),
    ("obstacle_point", "parameter", 3, "Real", "m", "plane point or sphere centre in the base frame"),
    ("obstacle_normal", "parameter", 3, "Real", "1", "plane normal towards the free side, base frame"),
    ("obstacle_radius", "parameter", 1, "Real", "m", "sphere radius"),
    ("obstacle_stiffness", "parameter", 1, "Real", "N/m", "penalty contact stiffness"),
    ("obstacle_damping", "parameter", 1, "Real", "N.s/m", "penalty contact damping"),
    ("start_pose", "parameter", 6, "Real", ["m", "m", "m", "rad", "rad", "rad"],
     "platform pose at t = 0, [x, y, z, roll, pitch, yaw] in the base frame"),
    ("dxl_goal_position", "input", 6, "Integer", None,
     "servo goal position register [ticks, 0..4095]"),
    ("ext_force", "input", 3, "Real", "N", "external force on body ext_body, base frame"),
    ("ext_torque", "input", 3, "Real", "N.m", "external torque on body ext_body, base frame"),
    ("ext_body", "input", 1, "Integer", None,
     "body of the external wrench: 0 none, 1 platform, 2..7 cranks 1..6, 8..13 rods 1..6 [1]"),
    ("ext_point", "input", 3, "Real", "m", "point of the external force in the body frame"),
    ("dxl_present_position", "output", 6, "Integer", None, "servo present position register [ticks]"),
    ("dxl_present_speed", "output", 6, "Integer", None,
     "servo present speed register [0.114 rpm, bit 10 = negative servo sense]"),
    ("dxl_present_load", "output", 6, "Integer", None,
     "servo present load register [0.1 % of stall torque, bit 10 = negative servo sense]"),
    ("dxl_current", "output", 6, "Integer", None, "servo current register [4.5 mA, 2048 = zero]"),
    ("pose", "output", 6, "Real", ["m", "m", "m", "rad", "rad", "rad"],
     "true platform pose [x, y, z, roll, pitch, yaw], R = Rz Ry Rx"),
    ("twist", "output", 6, "Real", ["m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s"],
     "true platform origin velocity and angular velocity, base frame"),
    ("joint_angle", "output", 6, "Real", "rad", "true crank angle about -y_m"),
    ("joint_torque", "output", 6, "Real", "N.m",
     "true output-shaft torque the motor applies to its crank (about -y_m)"),
    ("motor_torque", "output", 6, "Real", "N.m",
     "torque per current times motor current (includes rotor inertia and friction)"),
    ("applied_wrench", "output", 6, "Real", ["N", "N", "N", "N.m", "N.m", "N.m"],
     "scenario force and torque as applied, base frame"),
    ("true_wrench", "output", 6, "Real", ["N", "N", "N", "N.m", "N.m", "N.m"],
     "scenario wrench plus contact force projected on the platform, [F; E^T m]"),
    ("contact_point", "output", 3, "Real", "m", "obstacle contact point in the base frame (0 if none)"),
    ("contact_force", "output", 3, "Real", "N", "obstacle contact force on the robot, base frame"),
    ("constraint_error", "output", 1, "Real", "m", "largest joint position mismatch"),
]
# String parameters (name, description); the binary holds up to STRING_CAPACITY - 1 bytes.
STRINGS = [
    ("robot_file", "robot parameter file (TOML); empty: the robot file inside the FMU"),
    ("robot_overrides", "overrides of the true robot: JSON object or 'key=value;...'"),
]
STRING_CAPACITY = 4096
VR_BASE = {"Real": 1, "Integer": 1001, "String": 2001}


def layout() -> list[tuple[str, str, int, int, int]]:
    """Per row of :data:`VARIABLES`: (base, type, first index in its type's C array, size,
    group), group = the row's index among inputs and outputs (-1 for parameters)."""
    offsets, rows, group = {"Real": 0, "Integer": 0}, [], 0
    for base, causality, size, kind, *_ in VARIABLES:
        rows.append((base, kind, offsets[kind], size, -1 if causality == "parameter" else group))
        offsets[kind] += size
        group += causality != "parameter"
    return rows


def layout_text() -> str:
    """The layout as one line; the C binary carries its build's copy and the slave refuses
    to run against a binary built from another table."""
    return ";".join(f"{base}:{kind}:{first}:{size}:{group}"
                    for base, kind, first, size, group in layout())


def parse_overrides(text: str) -> dict:
    """``'{"a.b": 1}'`` (JSON) or ``'a.b=1; c.d=[1, 2]'`` to a dict of dotted keys.

    Raises
    ------
    ValueError
        The text is neither, naming the offending part.
    """
    text = text.strip()
    if not text:
        return {}
    if text.startswith("{"):
        try:
            parsed = json.loads(text)
        except json.JSONDecodeError as error:
            raise ValueError(f"robot_overrides: not valid JSON: {error}") from None
        if not isinstance(parsed, dict):
            raise ValueError("robot_overrides: JSON must be an object of dotted keys")
        return parsed
    overrides = {}
    for item in filter(None, (part.strip() for part in text.split(";"))):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"robot_overrides: '{item}' is not key=value")
        try:
            overrides[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            overrides[key.strip()] = value.strip()
    return overrides


def start_values(robot) -> dict[str, list]:
    """Start value of every parameter and input (the model description's and the C
    binary's): the home pose, and as goals the servo ticks of its cranks."""
    home_ticks = mx64.position_register(crank_angles(robot, robot.home_pose),
                                        mx64.ServoConstants.from_robot(robot))
    return {
        "substeps": [1], "obstacle_kind": [0], "obstacle_point": [0.0, 0.0, 0.0],
        "obstacle_normal": [0.0, 0.0, 1.0], "obstacle_radius": [0.05],
        "obstacle_stiffness": [2.0e4], "obstacle_damping": [20.0],
        "start_pose": robot.home_pose.tolist(), "dxl_goal_position": home_ticks.tolist(),
        "ext_force": [0.0] * 3, "ext_torque": [0.0] * 3, "ext_body": [0],
        "ext_point": [0.0] * 3,
    }


def element_names(base: str, size: int) -> list[str]:
    return [base] if size == 1 else [f"{base}[{k}]" for k in range(1, size + 1)]


class PlantSlave:
    """One FMU instance's plant, on the binary's arrays.

    ``reals``, ``integers`` and ``dirty`` are writable memoryviews of the instance's C
    arrays (float64, int32, one byte per group: set by the binary when an input of the group
    is written). Raises on bad parameters (the binary logs the exception and answers
    fmi2Error).
    """

    def __init__(self, reals, integers, dirty, robot_file: str, robot_overrides: str,
                 binary_layout: str):
        if binary_layout != layout_text():
            raise RuntimeError("the FMU's binary and its Python code come from different "
                               "builds (variable layouts differ): rebuild the FMU")
        self.arrays = {"Real": np.frombuffer(reals, dtype=np.float64),
                       "Integer": np.frombuffer(integers, dtype=np.int32)}
        self.dirty = np.frombuffer(dirty, dtype=np.uint8)
        self.rows = {base: (kind, slice(first, first + size))
                     for base, kind, first, size, _ in layout()}
        self.groups = [base for base, *_, group in layout() if group >= 0]
        robot = load_robot(robot_file or None, parse_overrides(robot_overrides))
        kind = int(self._values("obstacle_kind")[0])
        if kind not in (0, 1, 2):
            raise ValueError(f"obstacle_kind: must be 0, 1 or 2, got {kind}")
        obstacle = Obstacle(kind=("none", "plane", "sphere")[kind],
                            point_B=np.array(self._values("obstacle_point")),
                            normal_B=np.array(self._values("obstacle_normal")),
                            radius_m=self._values("obstacle_radius")[0],
                            stiffness_N_per_m=self._values("obstacle_stiffness")[0],
                            damping_Ns_per_m=self._values("obstacle_damping")[0])
        self.plant = Rss6PlantSim(robot, substeps=int(self._values("substeps")[0]),
                                  obstacle=obstacle)
        self.plant.setup(self._values("start_pose"))   # goals start at the present ticks
        for base in ("ext_force", "ext_torque", "ext_body", "ext_point"):
            self.dirty[self.groups.index(base)] = 1
        self._push_inputs()

    def _values(self, base: str) -> list:
        kind, where = self.rows[base]
        return self.arrays[kind][where].tolist()

    def _push_inputs(self) -> None:
        """Hand every input written since the last step to the plant (which checks it)."""
        for group in np.flatnonzero(self.dirty).tolist():
            self.dirty[group] = 0
            base = self.groups[group]
            values = self._values(base)
            try:
                self.plant.set(base, values)
            except Exception:         # find the element to name it (error path only)
                for name, value in zip(element_names(base, len(values)), values):
                    self.plant.set(name, value)
                raise

    def do_step(self, t: float, h: float) -> None:
        try:
            self._push_inputs()
        except Exception as error:
            raise ValueError(f"input refused: {error}") from None
        self.plant.do_step(t, h)

    def fill(self, group: int) -> None:
        """Write one output group of the present state into the binary's array."""
        base = self.groups[group]
        kind, where = self.rows[base]
        self.arrays[kind][where] = self.plant.output_values(base)

    def close(self) -> None:
        self.plant.close()
