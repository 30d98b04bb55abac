"""Write CascadeController's ``modelDescription.xml`` and ``cascade_fmu_generated.h``.

Parameters are the controller's settings table (``rss6_cascade_settings_table`` in the
controller core, read through ``controller.cascade``): one FMI variable per robot.toml key
and list element, named like the key (``controller.impedance.mass[1]``), with the start
value from the parameter file. Inputs and outputs follow the controller role's contract (docs/contracts.md). The header gives
the C glue the same value references, the default settings and the GUID, so nothing is
typed twice.

Usage (from the repository root, as fmus/controller/build.mk calls it)::

    python fmus/controller/generate.py --out fmus/build/CascadeController_generated
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from xml.sax.saxutils import quoteattr

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "common"))

from controller.core import settings_from_robot, settings_table  # noqa: E402
from fmi2_model_description import (document_guid, element_names, model_description as document,  # noqa: E402
                                    scalar_variable)
from models.params import load_robot  # noqa: E402

SETTINGS_VR = 1000
POSE_UNITS = ["m", "m", "m", "rad", "rad", "rad"]
WRENCH_UNITS = ["N", "N", "N", "N.m", "N.m", "N.m"]
# name, FMI type, causality, first value reference, count, units, description
IO_VARIABLES = [
    ("position", "Real", "input", 1, 6, ["rad"] * 6, "Measured crank angle of servo"),
    ("velocity", "Real", "input", 7, 6, ["rad/s"] * 6, "Measured crank rate of servo"),
    ("current", "Real", "input", 13, 6, ["A"] * 6,
     "Measured motor current of servo, signed as drive current"),
    ("bus_ok", "Boolean", "input", 1, 1, None,
     "The bus delivered a valid measurement this period (false: the monitor skips it)"),
    ("goal_position", "Real", "output", 101, 6, ["rad"] * 6, "Goal crank angle for servo"),
    ("wrench_est", "Real", "output", 111, 6, WRENCH_UNITS,
     "Estimated external wrench on the platform, generalised [F; E^T m] in the base frame"),
    ("pose_cmd", "Real", "output", 121, 6, POSE_UNITS,
     "Commanded platform pose [x, y, z, roll, pitch, yaw] sent to IK"),
    ("pose_measured", "Real", "output", 131, 6, POSE_UNITS,
     "Platform pose from the measured crank angles (forward kinematics)"),
    ("tau_expected", "Real", "output", 141, 6, ["N.m"] * 6,
     "Expected drive torque u of servo for the measured state, no external load"),
    ("tau_diff", "Real", "output", 151, 6, ["N.m"] * 6,
     "Torque from the current minus the expected torque, servo"),
    ("mode", "Integer", "output", 1, 1, None,
     "Force monitor mode: 0 TRACKING, 1 COLLISION_STOP, 2 COMPLIANT, 3 RECOVERING, 4 FAULT"),
    ("clamped", "Boolean", "output", 2, 1, None,
     "The wanted pose was infeasible this period and the last feasible one was kept"),
    ("waiting", "Boolean", "output", 3, 1, None,
     "No valid measurement yet (bus_ok false or the measured cranks give no pose): the start "
     "pose's goals are held, mode stays TRACKING and the force monitor has not started"),
]
STRING_PARAMETERS = [
    ("controller.trajectory.kind", 1, "TRAJECTORY_KIND",
     "Trajectory: hold, circle, heave, p2p or waypoints"),
    ("controller.trajectory.waypoint_file", 2, "WAYPOINT_FILE",
     "CSV of waypoints t,x,y,z,roll,pitch,yaw (s, m, rad) for kind waypoints"),
]


def model_variables(robot) -> tuple[list[str], list[int], list[str]]:
    """ScalarVariable elements, the 1-based indices of the outputs and the units used."""
    variables, outputs, units_used = [], [], []
    for name, fmi_type, causality, first_vr, count, units, description in IO_VARIABLES:
        for k, element in enumerate(element_names(name, count)):
            text = f"{description} {k + 1}" if count > 1 and "servo" in description else description
            if fmi_type == "Real":
                type_xml = (f'<Real unit="{units[k]}" start="0"/>' if causality == "input"
                            else f'<Real unit="{units[k]}"/>')
                units_used.append(units[k])
            elif fmi_type == "Integer":
                type_xml = '<Integer min="0" max="4"/>'
            else:
                type_xml = '<Boolean start="true"/>' if causality == "input" else "<Boolean/>"
            variability = "continuous" if fmi_type == "Real" else "discrete"
            if causality == "output":
                variability = "discrete"
            variables.append(scalar_variable(element, first_vr + k, causality, variability,
                                             text, type_xml,
                                             "calculated" if causality == "output" else None))
            if causality == "output":
                outputs.append(len(variables))
    defaults = settings_from_robot(robot)
    for entry in settings_table():
        for k, element in enumerate(element_names(entry["key"], entry["count"])):
            index = entry["index"] + k
            if entry["is_integer"]:
                type_xml = f'<Integer start="{int(defaults[index])}"/>'
            else:
                type_xml = f'<Real unit="{entry["units"][k]}" start="{float(defaults[index])!r}"/>'
                units_used.append(entry["units"][k])
            variables.append(scalar_variable(element, SETTINGS_VR + index, "parameter",
                                             "fixed", entry["description"], type_xml,
                                             "exact"))
    for key, vr, _, description in STRING_PARAMETERS:
        start = robot[key] if key in robot.values else ""
        variables.append(scalar_variable(key, vr, "parameter", "fixed", description,
                                         f"<String start={quoteattr(start)}/>", "exact"))
    return variables, outputs, units_used


def model_description(robot) -> str:
    variables, outputs, units = model_variables(robot)
    return document(
        "CascadeController",
        "Three-layer cascaded controller of the rss6 6-RSS robot: force monitor, impedance "
        "layer, feasibility, IK", "fmus/controller/generate.py from models/robot.toml",
        robot["bus.control_period_s"], units, variables, outputs)


def c_header(robot, guid: str) -> str:
    defaults = settings_from_robot(robot)
    table = settings_table()
    integer_flags = [0] * len(defaults)
    lines = ["/* Generated by fmus/controller/generate.py from models/robot.toml: do not edit. */",
             "#ifndef CASCADE_FMU_GENERATED_H", "#define CASCADE_FMU_GENERATED_H", "",
             '#include "rss6/cascade.h"', "", f'#define CC_GUID "{guid}"',
             f"#define CC_VR_SETTINGS {SETTINGS_VR}"]
    for name, _, _, first_vr, _, _, _ in IO_VARIABLES:
        lines.append(f"#define CC_VR_{name.upper()} {first_vr}")
    for key, vr, macro, _ in STRING_PARAMETERS:
        lines.append(f"#define CC_VR_{macro} {vr}")
    kind = robot["controller.trajectory.kind"]
    lines.append(f'#define CC_DEFAULT_TRAJECTORY_KIND "{kind}"')
    for entry in table:
        macro = entry["key"].upper().replace(".", "_")
        lines.append(f"#define CC_SETTING_{macro} {entry['index']}")
        for k in range(entry["count"]):
            integer_flags[entry["index"] + k] = int(entry["is_integer"])
    values = ",\n    ".join(repr(float(v)) for v in defaults)
    flags = ", ".join(str(f) for f in integer_flags)
    lines += ["", "static const double CC_DEFAULT_SETTINGS[RSS6_CASCADE_N_SETTINGS] = {",
              f"    {values}}};", "",
              "static const unsigned char CC_SETTING_IS_INTEGER[RSS6_CASCADE_N_SETTINGS] = {",
              f"    {flags}}};", "", "#endif", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--robot", type=Path, help="parameter file (default models/robot.toml)")
    args = parser.parse_args(argv)
    robot = load_robot(args.robot)
    xml = model_description(robot)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "modelDescription.xml").write_text(xml)
    (args.out / "cascade_fmu_generated.h").write_text(c_header(robot, document_guid(xml)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
