"""Generate DynamixelBus's ``modelDescription.xml`` and its C variable header from robot.toml.

One table (:data:`VARIABLES`) is the single source of the bus FMU's variables: names, value
references, types, causality, units, descriptions and start values (parameters take theirs
from ``models/robot.toml``). The C model (``bus_fmu.c``) builds its data struct and its
accessor tables from the X-macros in the generated header, so XML and C cannot disagree.

Usage (the build does this)::

    python fmus/bus/make_model_description.py --robot models/robot.toml \
        --xml fmus/build/DynamixelBus.gen/modelDescription.xml \
        --header fmus/build/DynamixelBus.gen/bus_variables.h
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "common"))

from fmi2_model_description import (document_guid, element_names, model_description,  # noqa: E402
                                    scalar_variable)
from models.params import load_robot  # noqa: E402

N_SERVOS = 6

@dataclass(frozen=True)
class Variable:
    """One scalar or 1-based array variable of the bus FMU.

    kind: "input", "output" or "parameter". For Integer, Boolean and String (no unit
    attribute in FMI 2.0) the unit is written into the description.
    """

    name: str
    type: str          # "Real", "Integer", "Boolean", "String"
    kind: str
    unit: str
    description: str
    count: int = 1
    start: object = None   # list (count > 1), scalar, or None (outputs: calculated)


def variables(robot) -> list[Variable]:
    """The bus FMU's variables with start values from the robot parameters."""
    six = N_SERVOS
    return [
        # host side
        Variable("goal_position", "Real", "input", "rad", "Joint goal angle of servo i",
                 six, [0.0] * six),
        Variable("position", "Real", "output", "rad",
                 "Joint angle of servo i from its last good present position", six),
        Variable("velocity", "Real", "output", "rad/s",
                 "Joint velocity of servo i from its last good present speed", six),
        Variable("current", "Real", "output", "A",
                 "Joint current of servo i (positive = positive drive torque)", six),
        Variable("load", "Real", "output", "1",
                 "Present load of servo i in the joint sense, fraction of the maximum torque",
                 six),
        Variable("cycle_time", "Real", "output", "s",
                 "Bus time of the last delivered cycle (writes, reads, return delays, timeouts)"),
        # servo side
        Variable("dxl_present_position", "Integer", "input", "ticks",
                 "Present position register (36) of servo i, 0..4095", six,
                 list(robot["servo.zero_offset_ticks"])),
        Variable("dxl_present_speed", "Integer", "input", "register",
                 "Present speed register (38) of servo i, 0..2047, bit 10 = direction", six,
                 [0] * six),
        Variable("dxl_present_load", "Integer", "input", "register",
                 "Present load register (40) of servo i, 0..2047, bit 10 = direction", six,
                 [0] * six),
        Variable("dxl_current", "Integer", "input", "register",
                 "Current register (68) of servo i, I = 4.5 mA (value - 2048)", six,
                 [2048] * six),
        Variable("dxl_goal_position", "Integer", "output", "ticks",
                 "Goal position register (30) of servo i as received over the bus", six),
        # bus health
        Variable("bus_ok", "Boolean", "output", "1",
                 "False while some servo has failed failure_limit consecutive reads"),
        Variable("overrun", "Boolean", "output", "1",
                 "The last delivered cycle took longer than control_period"),
        Variable("error_count", "Integer", "output", "replies",
                 "Status replies that were missing, corrupted or inconsistent, since start"),
        Variable("injected_faults", "Integer", "output", "replies",
                 "Status replies the fault generator lost, delayed or corrupted (sim mode)"),
        Variable("overrun_count", "Integer", "output", "cycles",
                 "Cycles longer than control_period, since start"),
        Variable("servo_error", "Integer", "output", "bits",
                 "Error byte of servo i's last good status packet (0 voltage, 1 angle limit, "
                 "2 overheating, 3 range, 4 checksum, 5 overload, 6 instruction)", six),
        # parameters
        Variable("servo_id", "Integer", "parameter", "id", "Dynamixel ID of servo i", six,
                 list(robot["servo.ids"])),
        Variable("zero_offset_ticks", "Integer", "parameter", "ticks",
                 "Position register of servo i at joint angle 0", six,
                 list(robot["servo.zero_offset_ticks"])),
        Variable("direction", "Integer", "parameter", "1",
                 "+1 or -1: servo i's positive sense relative to the joint's", six,
                 list(robot["servo.direction"])),
        Variable("baud_rate", "Integer", "parameter", "bit/s", "Bus baud rate (8N1)",
                 start=robot["bus.baud_rate_bps"]),
        Variable("return_delay", "Real", "parameter", "s",
                 "Servo return delay before each status packet (register 5 = value / 2 us)",
                 start=robot["bus.return_delay_s"]),
        Variable("read_mode", "String", "parameter", "-",
                 "'bulk': one BULK_READ per register group; 'read': one READ per servo and group",
                 start=robot["bus.read_mode"]),
        Variable("control_period", "Real", "parameter", "s",
                 "A bus cycle starts at every multiple of this period",
                 start=robot["bus.control_period_s"]),
        Variable("reply_timeout", "Real", "parameter", "s",
                 "Sim mode: time the host waits for a missing status packet",
                 start=robot["bus.reply_timeout_s"]),
        Variable("failure_limit", "Integer", "parameter", "reads",
                 "Consecutive failed reads of one servo that drop bus_ok",
                 start=robot["bus.failure_limit"]),
        Variable("fault_loss_rate", "Real", "parameter", "1",
                 "Sim mode: probability that a status packet is lost",
                 start=robot["bus.fault_loss_rate"]),
        Variable("fault_corrupt_rate", "Real", "parameter", "1",
                 "Sim mode: probability that one byte of a status packet is corrupted",
                 start=robot["bus.fault_corrupt_rate"]),
        Variable("fault_timeout_rate", "Real", "parameter", "1",
                 "Sim mode: probability that a servo answers after the host's timeout",
                 start=robot["bus.fault_timeout_rate"]),
        Variable("fault_seed", "Integer", "parameter", "1",
                 "Seed of the fault generator", start=robot["bus.fault_seed"]),
        Variable("speed_unit", "Real", "parameter", "rpm", "Present speed register LSB",
                 start=robot["servo.speed_unit_rpm"]),
        Variable("load_unit", "Real", "parameter", "1",
                 "Present load register LSB, fraction of the maximum torque",
                 start=robot["servo.load_unit_fraction"]),
        Variable("current_unit", "Real", "parameter", "A", "Current register LSB",
                 start=robot["servo.current_unit_A"]),
        Variable("serial_mode", "Boolean", "parameter", "1",
                 "True: talk to real servos through serial_device instead of simulating them",
                 start=False),
        Variable("serial_device", "String", "parameter", "-",
                 "Serial mode: tty path, e.g. /dev/ttyUSB0 or a pseudo-terminal",
                 start=""),
        Variable("serial_timeout", "Real", "parameter", "s",
                 "Serial mode: longest wait for the next reply bytes", start=0.05),
        Variable("serial_wire_time", "Boolean", "parameter", "1",
                 "Serial mode: cycle_time is the wire time of the cycle's bytes (as in sim "
                 "mode) instead of the wall clock, for a lock-step servo end",
                 start=False),
    ]


def _starts(variable: Variable) -> list[object]:
    if variable.start is None:
        return [None] * variable.count
    return list(variable.start) if variable.count > 1 else [variable.start]


def _format_start(type_: str, value: object) -> str:
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ == "Real":
        return repr(float(value))
    return str(value)


def assign_value_references(table: list[Variable]) -> dict[str, int]:
    """First value reference of each variable; per FMI type, counting from 1."""
    next_vr = {"Real": 1, "Integer": 1, "Boolean": 1, "String": 1}
    first = {}
    for variable in table:
        first[variable.name] = next_vr[variable.type]
        next_vr[variable.type] += variable.count
    return first


def model_description_xml(table: list[Variable]) -> str:
    """The complete modelDescription.xml text."""
    first_vr = assign_value_references(table)
    elements, outputs = [], []
    for variable in table:
        names = element_names(variable.name, variable.count)
        for offset, (name, start) in enumerate(zip(names, _starts(variable))):
            if variable.kind == "parameter":
                variability, initial = "fixed", "exact"
            elif variable.kind == "input":
                variability, initial = ("continuous" if variable.type == "Real"
                                        else "discrete"), None
            else:
                variability, initial = "discrete", "calculated"
            description = variable.description.replace("servo i", f"servo {offset + 1}")
            if variable.type != "Real":
                description += f" [{variable.unit}]"
            type_xml = f"<{variable.type}"
            if variable.type == "Real":
                type_xml += f' unit="{variable.unit}"'
            if start is not None:
                type_xml += f' start={quoteattr(_format_start(variable.type, start))}'
            elements.append(scalar_variable(name, first_vr[variable.name] + offset,
                                            variable.kind, variability, description,
                                            type_xml + "/>", initial))
            if variable.kind == "output":
                outputs.append(len(elements))
    units = [variable.unit for variable in table if variable.type == "Real"]
    return model_description(
        "DynamixelBus",
        "Dynamixel Protocol 1.0 serial bus between a host (SI) and six MX-64 servos "
        "(registers): real packets, baud-rate timing, seeded faults, optional real tty",
        "fmus/bus/make_model_description.py from models/robot.toml", table_step(table),
        units, elements, outputs)


def table_step(table: list[Variable]) -> float:
    """The default experiment's step: the bus's control period."""
    return float(next(v.start for v in table if v.name == "control_period"))


def _c_value(type_: str, value: object) -> str:
    if value is None:
        return {"Real": "0.0", "Integer": "0", "Boolean": "0", "String": '""'}[type_]
    if type_ == "Real":
        number = float(value)
        if not math.isfinite(number):
            raise ValueError(f"start value {value!r} is not finite")
        return repr(number)
    if type_ == "Boolean":
        return "1" if value else "0"
    if type_ == "String":
        return '"' + str(value).replace("\\", "\\\\").replace('"', '\\"') + '"'
    return str(int(value))


def c_header(table: list[Variable], guid: str) -> str:
    """X-macro lists ``X(name, first_vr, count, kind)`` per type and start-value arrays."""
    first_vr = assign_value_references(table)
    out = ["/* Generated by fmus/bus/make_model_description.py from models/robot.toml. */",
           "#ifndef RSS6_BUS_VARIABLES_H", "#define RSS6_BUS_VARIABLES_H", "",
           f'#define BUS_GUID "{guid}"', ""]
    kinds = {"input": "BUS_INPUT", "output": "BUS_OUTPUT", "parameter": "BUS_PARAMETER"}
    for type_ in ("Real", "Integer", "Boolean", "String"):
        rows = [v for v in table if v.type == type_]
        out.append(f"#define BUS_{type_.upper()}_VARIABLES(X) \\")
        out += [f"    X({v.name}, {first_vr[v.name]}, {v.count}, {kinds[v.kind]}) \\" for v in rows]
        out.append("")
    for variable in table:
        values = ", ".join(_c_value(variable.type, s) for s in _starts(variable))
        out.append(f"#define BUS_START_{variable.name} {{{values}}}")
    out += ["", "#endif", ""]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", type=Path, default=None)
    parser.add_argument("--xml", type=Path, required=True)
    parser.add_argument("--header", type=Path, required=True)
    args = parser.parse_args(argv)
    table = variables(load_robot(args.robot))
    xml = model_description_xml(table)
    for path, text in ((args.xml, xml), (args.header, c_header(table, document_guid(xml)))):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
