"""Rss6Plant.fmu's Python side: the Exudyn 6-RSS plant (``models.plant``) behind the FMU's C
binary (``fmus/plant/plant_fmu.c``).

The binary keeps every variable in C arrays (getters and setters never enter Python) and
calls Python only to start the plant (fmi2ExitInitializationMode), to step it (fmi2DoStep),
to compute an output group on its first read after a step, and to drop it. This module is
plumbing only: the layout of the variable table (``models/plant_variables.py``, one row per
FMI array, the single source of the model description, the C header, this layout and the
plant's own inputs and outputs) and :class:`PlantSlave`, which reads
parameters and inputs from the C arrays and writes outputs into them. It travels inside the
FMU (``resources/python/``) with the project modules it imports, loaded by
``fmu_loader.py`` so that it never mixes with another copy of them in the same process.

FMI 2.0 has units only on Real variables; Integer registers carry their unit in the
description.
"""
from __future__ import annotations

import numpy as np

from models import mx64
from models.params import load_robot, parse_overrides
from models.plant import OUTPUT_GROUP_OF, Obstacle, Rss6PlantSim, crank_angles
from models.plant_variables import STRINGS, VARIABLES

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

    ``reals``, ``integers``, ``dirty`` and ``fresh`` are writable memoryviews of the
    instance's C arrays (float64, int32, and one byte per group: ``dirty`` set by the binary
    when an input of the group is written, ``fresh`` set here when an output group is in the
    arrays for the present state). Raises on bad parameters (the binary logs the exception
    and answers fmi2Error).
    """

    def __init__(self, reals, integers, dirty, fresh, robot_file: str, robot_overrides: str,
                 binary_layout: str):
        if binary_layout != layout_text():
            raise RuntimeError("the FMU's binary and its Python code come from different "
                               "builds (variable layouts differ): rebuild the FMU")
        self.arrays = {"Real": np.frombuffer(reals, dtype=np.float64),
                       "Integer": np.frombuffer(integers, dtype=np.int32)}
        self.dirty = np.frombuffer(dirty, dtype=np.uint8)
        self.fresh = np.frombuffer(fresh, dtype=np.uint8)
        self.rows = {base: (kind, slice(first, first + size))
                     for base, kind, first, size, _ in layout()}
        self.groups = [base for base, *_, group in layout() if group >= 0]
        # the binary's output groups the plant computes together (registers, platform, ...)
        self.siblings = [[g for g, other in enumerate(self.groups)
                          if OUTPUT_GROUP_OF.get(other) == OUTPUT_GROUP_OF[base]]
                         if base in OUTPUT_GROUP_OF else [index]
                         for index, base in enumerate(self.groups)]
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
        """Write an output group of the present state into the binary's arrays, with the
        groups the plant computes with it (one call for the 24 servo registers)."""
        arrays, rows, output_values = self.arrays, self.rows, self.plant.output_values
        for sibling in self.siblings[group]:
            base = self.groups[sibling]
            kind, where = rows[base]
            arrays[kind][where] = output_values(base)
            self.fresh[sibling] = 1

    def close(self) -> None:
        self.plant.close()
