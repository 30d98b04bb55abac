"""The virtual robot: six MX-64T servos whose motion is a plant FMU, behind a serial line.

:class:`PlantServos` runs an FMU of the plant role (docs/contracts.md) through fmpy: goal
registers in, present registers out, the scenario's loads on its inputs, its truth outputs
recorded. :class:`VirtualRobot` is a servo end for ``rss6.servo_port.ServoPort``: the
firmware (``models.mx64_firmware``) answers the bytes, the plant moves the servos, a clock
says when:

- **lock-step**: plant time is the wire's time, counted from the bytes (10 bits per byte at
  the servos' baud-rate register, plus each return delay). A SYNC_WRITE opens a host cycle:
  its start is the next multiple of the control period (the idle line between cycles
  carries no bytes, so the period stands for it; the first one starts at the boundary at or
  before it). The present registers are sampled at the cycle's start, the new goals are
  taken and the plant runs one period with them before the cycle's reads are answered (from
  the sample): goals act from the start of their cycle, as the master's plant takes the
  simulated bus's goals in the step they are written. Deterministic: the same bytes give
  the same answers, however slow the machine.
- **real time**: plant time follows the wall clock from the first byte; goals act from the
  plant step after they arrive; each step's lateness is kept (``lateness_s``).

The plant has no torque-off input: a servo with the torque off keeps its last goal.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from cosim.master.contracts import check_contract
from cosim.master.slave import FmuSlave
from models.mx64_firmware import BROADCAST_ID, SYNC_WRITE, Mx64, ServoBus, baud_rate_bps

N_SERVOS = 6
BITS_PER_BYTE = 10            # 8N1
_REGISTERS = ("dxl_present_position", "dxl_present_speed", "dxl_present_load", "dxl_current")
# Outputs a plant may have beyond its contract; the firmware turns them into alarm bits.
_OPTIONAL = ("dxl_present_voltage", "dxl_present_temperature", "dxl_overload")


class PlantError(RuntimeError):
    """The FMU is not of the plant role, or a parameter or signal names no variable of it."""


@dataclass
class PlantSetup:
    """What a plant run needs besides the FMU: its step, parameters, loads and record.

    ``signals`` maps an input name (``ext_force[1]``) to functions of plant time summed
    into it; ``record`` names the outputs and inputs to keep every ``record_interval_s``.
    """

    step_s: float = 0.001
    parameters: dict[str, object] = field(default_factory=dict)
    signals: dict[str, list[Callable[[float], float]]] = field(default_factory=dict)
    record: list[str] = field(default_factory=list)
    record_interval_s: float | None = None
    record_if_present: list[str] = field(default_factory=list)   # the master's truth signals


class PlantServos:
    """An FMU of the plant role as the motion of six servos.

    Parameters
    ----------
    fmu_path : Path
        The plant FMU (``fmus/build/Rss6Plant.fmu`` by default in the CLI).
    setup : PlantSetup
    """

    def __init__(self, fmu_path: Path, setup: PlantSetup):
        self.slave = FmuSlave("plant", Path(fmu_path))
        variables = self.slave.variables()
        problems = check_contract("plant", variables)
        if problems:
            raise PlantError(f"{fmu_path} is not a plant: " + "; ".join(problems))
        for name in list(setup.parameters) + list(setup.signals) + setup.record:
            if name not in variables:
                raise PlantError(f"{fmu_path.name} has no variable {name!r}")
        self.setup_values = setup
        self.step_s = setup.step_s
        self.steps = 0
        self.goals = self.slave.group([f"dxl_goal_position[{k}]" for k in range(1, N_SERVOS + 1)])
        self.loads = self.slave.group(list(setup.signals)) if setup.signals else None
        names = [f"{base}[{k}]" for base in _REGISTERS for k in range(1, N_SERVOS + 1)]
        self.optional = [base for base in _OPTIONAL if f"{base}[1]" in variables]
        names += [f"{base}[{k}]" for base in self.optional for k in range(1, N_SERVOS + 1)]
        self.registers = self.slave.group(names)
        record = list(dict.fromkeys([*setup.record, *(
            name for name in setup.record_if_present if name in variables)]))
        self.recorded = self.slave.group(record) if record else None
        every = setup.record_interval_s or setup.step_s
        self.record_every = max(1, round(every / setup.step_s))
        self.rows: list[tuple] = []
        self.slave.setup(0.0, math.inf, setup.parameters)
        self.slave.start()
        self.last_goals = [int(v) for v in self.slave.get(self.goals)]
        self._record()

    @property
    def time_s(self) -> float:
        return self.steps * self.step_s

    def _record(self) -> None:
        if self.recorded is not None and self.steps % self.record_every == 0:
            self.rows.append((self.time_s, *self.slave.get(self.recorded)))

    def step(self, goal_ticks: Sequence[int]) -> None:
        """One plant step from `time_s` with these goal registers and the loads at its start."""
        t_s = self.time_s
        self.slave.set(self.goals, list(goal_ticks))
        if self.loads is not None:
            self.slave.set(self.loads, [sum(f(t_s) for f in self.setup_values.signals[name])
                                        for name in self.loads.names])
        self.slave.do_step(t_s, self.step_s)
        self.steps += 1
        self._record()

    def present(self) -> list[dict]:
        """Per servo: the present registers (and any optional condition) as the plant says."""
        values = self.slave.get(self.registers)
        by_name = dict(zip(self.registers.names, values))
        servos = []
        for k in range(1, N_SERVOS + 1):
            entry = {base: int(by_name[f"{base}[{k}]"]) for base in _REGISTERS}
            for base in self.optional:
                entry[base] = by_name[f"{base}[{k}]"]
            servos.append(entry)
        return servos

    def record_array(self) -> np.ndarray:
        """The recorded rows: ``time`` then ``plant.<name>`` per recorded variable."""
        names = self.recorded.names if self.recorded is not None else ()
        dtype = [("time", np.float64)] + [(f"plant.{n}", np.float64) for n in names]
        return np.array(self.rows, dtype=dtype)

    def end(self) -> None:
        self.slave.end()


def _load_present(servo: Mx64, registers: dict) -> None:
    servo.set_present(registers["dxl_present_position"], registers["dxl_present_speed"],
                      registers["dxl_present_load"], registers["dxl_current"],
                      voltage=registers.get("dxl_present_voltage"),
                      temperature=registers.get("dxl_present_temperature"),
                      overload=bool(registers.get("dxl_overload", False)))


class VirtualRobot:
    """A servo end (``receive``/``idle``) of six MX-64 moved by `plant`.

    Parameters
    ----------
    bus : ServoBus
        The six servos, in the plant's servo order.
    plant : PlantServos or None
        None: the servos do not move (the protocol alone, for benchmarks).
    lockstep : bool
        Lock-step (True) or real-time clock (module docstring).
    control_period_s : float
        The host's cycle in lock-step mode (``bus.control_period_s``).
    """

    def __init__(self, bus: ServoBus, plant: PlantServos | None, lockstep: bool,
                 control_period_s: float):
        self.bus = bus
        self.plant = plant
        self.lockstep = lockstep
        self.control_period_s = control_period_s
        self.wire_time_s = 0.0
        self.cycle_start_s = 0.0
        self.wall_start_s = None
        self.lateness_s: list[float] = []
        self.cycles = 0
        self.plant_goals = [s.goal_ticks() for s in bus.servos]
        if plant is not None:
            self.plant_goals = list(plant.last_goals)
            for servo, goal in zip(bus.servos, self.plant_goals):
                servo.write(30, bytes([goal & 0xFF, goal >> 8]))
                servo.table[24] = 0                # powered up: torque off until a goal
            self._sample()

    # ------------------------------------------------------------------ plant

    def _sample(self) -> None:
        for servo, registers in zip(self.bus.servos, self.plant.present()):
            _load_present(servo, registers)

    def _goals(self) -> list[int]:
        """The goals the plant gets: each servo's goal while its torque is on, else its last."""
        self.plant_goals = [s.goal_ticks() if s.torque_enabled else g
                            for s, g in zip(self.bus.servos, self.plant_goals)]
        return self.plant_goals

    def _run_plant_to(self, t_s: float) -> None:
        tolerance = 1e-9 * self.plant.step_s
        while self.plant.time_s + self.plant.step_s <= t_s + tolerance:
            self.plant.step(self._goals())

    @property
    def byte_time_s(self) -> float:
        return BITS_PER_BYTE / baud_rate_bps(self.bus.servos[0].value("baud_rate"))

    # ------------------------------------------------------------------ servo end

    def receive(self, data: bytes, now_s: float) -> list[tuple[float, bytes]]:
        """Bytes from the host: the (delay, status bytes) to send back."""
        if self.wall_start_s is None:
            self.wall_start_s = now_s
        replies = []
        for packet in self.bus.parser.feed(data, now_s):
            self.bus.packets_handled += 1
            opens_cycle = self.lockstep and packet.servo_id == BROADCAST_ID \
                and packet.instruction == SYNC_WRITE
            if opens_cycle:
                self._open_cycle()
            if self.lockstep:
                self.wire_time_s += packet.wire_bytes * self.byte_time_s
            executed = self.bus.execute(packet)
            if opens_cycle and self.plant is not None:
                self._run_plant_to(self.cycle_start_s + self.control_period_s)
            for reply in executed:
                if self.lockstep:
                    self.wire_time_s += reply.return_delay_s + len(reply.data) * self.byte_time_s
                    replies.append((0.0, reply.data))
                else:
                    replies.append((reply.return_delay_s, reply.data))
            if self.lockstep and self.plant is not None and not self.cycles:
                self._run_plant_to(self.wire_time_s)
                self._sample()
        return replies

    def _open_cycle(self) -> None:
        """A SYNC_WRITE starts a host cycle (lock-step): see the module docstring."""
        period = self.control_period_s
        if self.cycles == 0:     # the host's first cycle starts with it
            start_s = math.floor(self.wire_time_s / period + 1e-9) * period
        else:                    # the next period boundary the line is free at
            start_s = max(self.cycle_start_s + period,
                          math.ceil(self.wire_time_s / period - 1e-9) * period)
        self.cycle_start_s = self.wire_time_s = start_s
        self.cycles += 1
        if self.plant is not None:
            self._run_plant_to(start_s)
            self._sample()

    def idle(self, now_s: float) -> float | None:
        """Real time: one plant step if the wall clock is past it (bytes are served between
        steps, so a plant slower than real time still answers); the wait until the next."""
        if self.lockstep or self.plant is None or self.wall_start_s is None:
            return None
        elapsed_s = now_s - self.wall_start_s
        if self.plant.time_s + self.plant.step_s <= elapsed_s:
            self.plant.step(self._goals())
            self._sample()
            self.lateness_s.append(time.monotonic() - self.wall_start_s - self.plant.time_s)
        return self.plant.time_s + self.plant.step_s - (time.monotonic() - self.wall_start_s)

    def report(self) -> dict:
        """Plant time, cycles, packets and (real time) lateness figures."""
        report = {"mode": "lockstep" if self.lockstep else "realtime",
                  "plant_time_s": self.plant.time_s if self.plant is not None else None,
                  "wire_time_s": self.wire_time_s, "host_cycles": self.cycles,
                  "packets": self.bus.packets_handled, "bad_checksums": self.bus.bad_checksums}
        if not self.lockstep and self.lateness_s:
            lateness = np.asarray(self.lateness_s)
            report.update(max_lateness_s=float(lateness.max()),
                          mean_lateness_s=float(lateness.mean()),
                          late_steps=int((lateness > self.plant.step_s).sum()))
        return report


def make_servos(ids: Sequence[int], baud_bps: float, return_delay_s: float) -> ServoBus:
    """Six MX-64 configured as the robot's: IDs, baud-rate and return-delay registers."""
    from models.mx64_firmware import RETURN_DELAY_UNIT_S, baud_register

    delay = round(return_delay_s / RETURN_DELAY_UNIT_S)
    return ServoBus([Mx64(i, baud_register(baud_bps), delay) for i in ids])


def plant_setup(scenario, sets: Mapping[str, str] | None = None) -> PlantSetup:
    """The plant's part of a scenario (``cosim.master.scenario.Scenario`` or None): step, .ssd and
    scenario parameters, ``[[signals]]`` on plant inputs, recorded plant variables."""
    from cosim.master.paths import DEFAULT_SYSTEM
    from cosim.master.runner import TRUTH_SIGNALS
    from cosim.master.signals import make_signal
    from cosim.master.ssd import read_ssd

    system = read_ssd(scenario.system if scenario is not None else DEFAULT_SYSTEM)
    spec = system.components["plant"]
    setup = PlantSetup(step_s=spec.step_s or 0.001, parameters=dict(spec.parameters))
    if scenario is None:
        return setup
    setup.step_s = scenario.components.get("plant", {}).get("step_s", setup.step_s)
    items = list(scenario.parameters.items()) + list((sets or {}).items())
    for key, value in items:
        component, _, variable = key.partition(".")
        if component == "plant":
            setup.parameters[variable] = value
    for spec_ in scenario.signals:
        component, _, variable = spec_["target"].partition(".")
        if component == "plant":
            setup.signals.setdefault(variable, []).append(make_signal(spec_))
    setup.record = [name.partition(".")[2] for name in scenario.record if name.startswith("plant.")]
    setup.record_if_present = [name.partition(".")[2] for name in TRUTH_SIGNALS
                               if name.startswith("plant.")]
    setup.record_interval_s = scenario.record_interval_s
    return setup
