"""Rss6Plant.fmu: the Exudyn 6-RSS plant (``models.plant``) as an FMI 2.0 co-simulation slave.

Built by pythonfmu (``fmus/plant/build_fmu.py``, ``make setup``). pythonfmu runs this
module in the host's interpreter, so it imports the installed ``models`` package. This file
is plumbing only: FMI variables <-> :class:`models.plant.Rss6PlantSim`. Every error is
logged with its cause and turned into an error status; nothing raises into the host.

Variables: the plant contract of docs/plant.md (SPEC section 4). FMI 2.0 has units only
on Real variables; Integer registers carry their unit in the description.
"""
from __future__ import annotations

import json
import operator
import traceback
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

# (base name, size, FMI type, unit per element or one unit, description); unit None = Integer
_PARAMETERS = [
    ("substeps", 1, "Integer", None, "Exudyn steps per communication step [1]"),
    ("obstacle_kind", 1, "Integer", None, "obstacle: 0 none, 1 plane, 2 sphere [1]"),
    ("obstacle_point", 3, "Real", "m", "plane point or sphere centre in the base frame"),
    ("obstacle_normal", 3, "Real", "1", "plane normal towards the free side, base frame"),
    ("obstacle_radius", 1, "Real", "m", "sphere radius"),
    ("obstacle_stiffness", 1, "Real", "N/m", "penalty contact stiffness"),
    ("obstacle_damping", 1, "Real", "N.s/m", "penalty contact damping"),
    ("start_pose", 6, "Real", ["m", "m", "m", "rad", "rad", "rad"],
     "platform pose at t = 0, [x, y, z, roll, pitch, yaw] in the base frame"),
]
_INPUTS = [
    ("dxl_goal_position", 6, "Integer", None, "servo goal position register [ticks, 0..4095]"),
    ("ext_force", 3, "Real", "N", "external force on body ext_body, base frame"),
    ("ext_torque", 3, "Real", "N.m", "external torque on body ext_body, base frame"),
    ("ext_body", 1, "Integer", None,
     "body of the external wrench: 0 none, 1 platform, 2..7 cranks 1..6, 8..13 rods 1..6 [1]"),
    ("ext_point", 3, "Real", "m", "point of the external force in the body frame"),
]
_OUTPUTS = [
    ("dxl_present_position", 6, "Integer", None, "servo present position register [ticks]"),
    ("dxl_present_speed", 6, "Integer", None,
     "servo present speed register [0.114 rpm, bit 10 = negative servo sense]"),
    ("dxl_present_load", 6, "Integer", None,
     "servo present load register [0.1 % of stall torque, bit 10 = negative servo sense]"),
    ("dxl_current", 6, "Integer", None, "servo current register [4.5 mA, 2048 = zero]"),
    ("pose", 6, "Real", ["m", "m", "m", "rad", "rad", "rad"],
     "true platform pose [x, y, z, roll, pitch, yaw], R = Rz Ry Rx"),
    ("twist", 6, "Real", ["m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s"],
     "true platform origin velocity and angular velocity, base frame"),
    ("joint_angle", 6, "Real", "rad", "true crank angle about -y_m"),
    ("joint_torque", 6, "Real", "N.m",
     "true output-shaft torque the motor applies to its crank (about -y_m)"),
    ("motor_torque", 6, "Real", "N.m",
     "torque per current times motor current (includes rotor inertia and friction)"),
    ("applied_wrench", 6, "Real", ["N", "N", "N", "N.m", "N.m", "N.m"],
     "scenario force and torque as applied, base frame"),
    ("true_wrench", 6, "Real", ["N", "N", "N", "N.m", "N.m", "N.m"],
     "scenario wrench plus contact force projected on the platform, [F; E^T m]"),
    ("contact_point", 3, "Real", "m", "obstacle contact point in the base frame (0 if none)"),
    ("contact_force", 3, "Real", "N", "obstacle contact force on the robot, base frame"),
    ("constraint_error", 1, "Real", "m", "largest joint position mismatch"),
]
_INPUT_NAMES = {base for base, *_ in _INPUTS}
_OUTPUT_SIZES = {base: size for base, size, *_ in _OUTPUTS}
_STRINGS = [
    ("robot_file", "robot parameter file (TOML); empty: models/robot.toml"),
    ("robot_overrides", "overrides of the true robot: JSON object or 'key=value;...'"),
]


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


def _is_run(indices: list[int]) -> bool:
    """Consecutive increasing integers (so a slice selects them)."""
    return indices == list(range(indices[0], indices[0] + len(indices)))


def _names(base: str, size: int) -> list[str]:
    return [base] if size == 1 else [f"{base}[{k}]" for k in range(1, size + 1)]


class Rss6Plant(Fmi2Slave):
    """FMI slave around :class:`models.plant.Rss6PlantSim`."""

    author = "rss6"
    description = ("6-RSS parallel manipulator with six Dynamixel MX-64T servos: Exudyn "
                   "multibody plant, servo PID on registers, external wrenches, obstacle")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        from controller.core import ControllerCore   # the host's packages (see module doc)
        from models import mx64
        from models.params import load_robot
        robot = load_robot()
        home_ticks = mx64.position_register(ControllerCore(robot).ik(robot.home_pose)[6::3],
                                            mx64.ServoConstants.from_robot(robot))
        self.values = {
            "substeps": np.array([1]), "obstacle_kind": np.array([0]),
            "obstacle_point": np.zeros(3), "obstacle_normal": np.array([0.0, 0.0, 1.0]),
            "obstacle_radius": np.array([0.05]), "obstacle_stiffness": np.array([2.0e4]),
            "obstacle_damping": np.array([20.0]), "start_pose": robot.home_pose.copy(),
            "dxl_goal_position": home_ticks, "ext_force": np.zeros(3),
            "ext_torque": np.zeros(3), "ext_body": np.array([0]), "ext_point": np.zeros(3),
        }
        self.strings = {"robot_file": "", "robot_overrides": ""}
        # parameters and staged inputs as lists of floats: a master's set is a slice assignment
        self.values = {base: np.asarray(value, dtype=float).tolist()
                       for base, value in self.values.items()}
        self.units: dict[str, str] = {}
        self.output_names: list[tuple[str, int]] = []   # flat output index -> (base, index)
        self.output_index: dict[str, dict[int, int]] = {"Real": {}, "Integer": {}}
        self.input_index: dict[str, dict[int, tuple[str, int]]] = {"Real": {}, "Integer": {}}
        self.read_plans: dict[tuple, object] = {}       # (kind, vrs) -> read plan or False
        self.write_plans: dict[tuple, object] = {}      # (kind, vrs) -> write plan or False
        self.inputs_changed: set[str] = set()
        self.plant = None
        self.failure = ""          # the first error's message; non-empty: do_step refuses
        for table, causality in ((_PARAMETERS, Fmi2Causality.parameter),
                                 (_INPUTS, Fmi2Causality.input),
                                 (_OUTPUTS, Fmi2Causality.output)):
            for base, size, kind, unit, text in table:
                self._register(base, size, kind, unit, text, causality)
        for name, text in _STRINGS:
            self.register_variable(String(
                name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                description=text, getter=lambda n=name: self.strings[n],
                setter=lambda value, n=name: self.strings.__setitem__(n, value)))

    def _register(self, base, size, kind, unit, text, causality) -> None:
        units = unit if isinstance(unit, list) else [unit] * size
        for index, name in enumerate(_names(base, size)):
            kwargs = dict(causality=causality, description=text)
            if causality == Fmi2Causality.parameter:
                kwargs["variability"] = Fmi2Variability.fixed
            elif causality == Fmi2Causality.output:
                kwargs.update(variability=Fmi2Variability.discrete if kind == "Integer"
                              else Fmi2Variability.continuous, initial=Fmi2Initial.exact)
            else:
                kwargs["variability"] = Fmi2Variability.discrete if kind == "Integer" \
                    else Fmi2Variability.continuous
            if causality == Fmi2Causality.output:
                kwargs["getter"] = lambda k=len(self.output_names): self._output(k)
                self.output_index[kind][len(self.vars)] = len(self.output_names)   # vr -> flat
                self.output_names.append((base, index))
            else:
                if causality == Fmi2Causality.input:
                    self.input_index[kind][len(self.vars)] = (base, index)   # vr -> staging
                kwargs["getter"] = lambda b=base, i=index: self.values[b][i]
                kwargs["setter"] = lambda value, b=base, i=index, n=name: self._set(b, i, n, value)
            self.register_variable(Integer(name, **kwargs) if kind == "Integer"
                                   else Real(name, **kwargs))
            if kind == "Real":
                self.units[name] = units[index]

    # ------------------------------------------------------------ modelDescription units

    def to_xml(self, model_options=dict()) -> Element:
        """pythonfmu's description plus units on every Real and their UnitDefinitions."""
        root = super().to_xml(model_options)
        for variable in root.iter("ScalarVariable"):
            real = variable.find("Real")
            if real is not None:
                real.set("unit", self.units[variable.get("name")])
        definitions = Element("UnitDefinitions")
        for unit in sorted(set(self.units.values())):
            SubElement(definitions, "Unit", attrib={"name": unit})
        position = list(root).index(root.find("CoSimulation")) + 1
        root.insert(position, definitions)
        return root

    # ------------------------------------------------------------ plumbing

    def _fail(self, message: str) -> None:
        self.log(message, status=Fmi2Status.error, category="logStatusError")
        self.failure = self.failure or message

    def _output(self, flat_index: int):
        if self.plant is None:
            return 0
        base, index = self.output_names[flat_index]
        return self.plant.output_values(base)[index]   # computed by the plant on first read

    def _fast_outputs(self, vrs, kind: str):
        """This step's outputs by value reference if all vrs are outputs of ``kind``, else None.

        pythonfmu's own getters call one Python getter per variable; a master reads ~50
        outputs per step, in the same groups every step. Each group of vrs gets a read plan
        once (the outputs it touches, where each vr sits in their concatenation); the plant
        computes only the outputs read (docs/plant.md). A group that reads whole outputs in
        their own order (the usual case) is served as the concatenation itself.
        """
        if self.plant is None:
            return None
        key = (kind, tuple(vrs))
        plan = self.read_plans.get(key)
        if plan is None:
            plan = self.read_plans[key] = self._read_plan(vrs, kind)
        if plan is False:
            return None
        bases, pick = plan
        output_values = self.plant.output_values
        values = []
        for base in bases:
            values += output_values(base)
        if pick is None:
            return values
        return list(pick(values)) if len(vrs) > 1 else [pick(values)]

    def _read_plan(self, vrs, kind: str):
        """(output base names, picker or None for all of them in order), or False."""
        index = self.output_index[kind]
        if not vrs or not all(vr in index for vr in vrs):
            return False
        wanted = [self.output_names[index[vr]] for vr in vrs]
        bases = list(dict.fromkeys(base for base, _ in wanted))
        start, offset = 0, {}
        for base in bases:
            offset[base] = start
            start += _OUTPUT_SIZES[base]
        positions = [offset[base] + i for base, i in wanted]
        if positions == list(range(start)):
            return bases, None
        return bases, operator.itemgetter(*positions)

    def get_real(self, vrs):
        values = self._fast_outputs(vrs, "Real")
        return super().get_real(vrs) if values is None else values

    def get_integer(self, vrs):
        values = self._fast_outputs(vrs, "Integer")
        return super().get_integer(vrs) if values is None else values

    def _fast_inputs(self, vrs, values, kind: str) -> bool:
        """Stage inputs of ``kind`` by value reference; False if any vr is not one.

        Like the reads, each group of vrs gets a write plan once: per input it touches, the
        elements written and where their values sit in ``values`` (slices when both run
        in order, the usual case: one list slice assignment per input).
        """
        key = (kind, tuple(vrs))
        plan = self.write_plans.get(key)
        if plan is None:
            plan = self.write_plans[key] = self._write_plan(vrs, kind)
        if plan is False:
            return False
        for base, elements, positions in plan:
            if type(positions) is slice:
                self.values[base][elements] = values[positions]
            else:
                staged = self.values[base]
                for element, position in zip(elements, positions):
                    staged[element] = values[position]
            self.inputs_changed.add(base)
        return True

    def _write_plan(self, vrs, kind: str):
        """[(input base name, element indices, positions in the values)], or False."""
        index = self.input_index[kind]
        if not vrs or not all(vr in index for vr in vrs):
            return False
        targets = [index[vr] for vr in vrs]
        plan = []
        for base in dict.fromkeys(base for base, _ in targets):
            positions = [p for p, (b, _) in enumerate(targets) if b == base]
            elements = [targets[p][1] for p in positions]
            if _is_run(positions) and _is_run(elements):
                plan.append((base, slice(elements[0], elements[-1] + 1),
                             slice(positions[0], positions[-1] + 1)))
            else:
                plan.append((base, elements, positions))
        return plan

    def set_integer(self, vrs, values):
        if not self._fast_inputs(vrs, values, "Integer"):
            super().set_integer(vrs, values)

    def set_real(self, vrs, values):
        if not self._fast_inputs(vrs, values, "Real"):
            super().set_real(vrs, values)

    def _set(self, base: str, index: int, name: str, value) -> None:
        # Staged here and checked by the plant at the next fmi2DoStep: pythonfmu turns any
        # raise into fmi2Fatal, so a bad value is logged and refused there (fmi2Discard).
        self.values[base][index] = value
        if base in _INPUT_NAMES:
            self.inputs_changed.add(base)

    def _push_inputs(self) -> None:
        if not self.inputs_changed:
            return
        changed, self.inputs_changed = self.inputs_changed, set()
        for base in changed:
            try:
                self.plant.set(base, self.values[base])
            except Exception:         # find the element to name it (error path only)
                for name, value in zip(_names(base, len(self.values[base])), self.values[base]):
                    self.plant.set(name, value)
                raise

    def exit_initialization_mode(self):
        try:
            from models.params import load_robot
            from models.plant import Obstacle, Rss6PlantSim
            robot = load_robot(self.strings["robot_file"] or None,
                               parse_overrides(self.strings["robot_overrides"]))
            kind = int(self.values["obstacle_kind"][0])
            if kind not in (0, 1, 2):
                raise ValueError(f"obstacle_kind: must be 0, 1 or 2, got {kind}")
            obstacle = Obstacle(kind=("none", "plane", "sphere")[kind],
                                point_B=np.array(self.values["obstacle_point"]),
                                normal_B=np.array(self.values["obstacle_normal"]),
                                radius_m=float(self.values["obstacle_radius"][0]),
                                stiffness_N_per_m=float(self.values["obstacle_stiffness"][0]),
                                damping_Ns_per_m=float(self.values["obstacle_damping"][0]))
            plant = Rss6PlantSim(robot, substeps=int(self.values["substeps"][0]),
                                 obstacle=obstacle)
            plant.setup(self.values["start_pose"])     # goals start at the present ticks
            self.plant = plant
            self.inputs_changed.update(("ext_force", "ext_torque", "ext_body", "ext_point"))
            self._push_inputs()
        except Exception as error:   # reported by the next fmi2DoStep
            self._fail(f"initialisation failed: {type(error).__name__}: {error}")

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self.failure or self.plant is None:
            self._fail(f"do_step refused: {self.failure or 'the plant is not initialised'}")
            return False
        try:
            self._push_inputs()
        except Exception as error:   # a bad input value: its name and the reason
            self._fail(f"input refused: {error}")
            return False
        try:
            self.plant.do_step(current_time, step_size)
        except Exception as error:
            self._fail(f"do_step at t = {current_time}: {error}")
            self.log(traceback.format_exc(), status=Fmi2Status.error, category="logStatusError")
            return False
        return True

    def terminate(self):
        if self.plant is not None:
            self.plant.close()
