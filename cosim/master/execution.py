"""The execution: slaves, connections, input signals and a recorder under a fixed-step algorithm.

Time is an integer tick count of the base step ``base_step_s``; slave ``k`` steps every
``step_multiple[k]`` ticks from ``t = n * base_step_s`` by ``step_multiple[k] * base_step_s``, so
time never drifts. Within one tick the due slaves step in causal order (Gauss–Seidel: a slave's
inputs are read just before it steps, so it sees outputs its predecessors produced in this tick)
or all at once (Jacobi: every due slave's inputs are read first, then all step).

Each slave's outputs that anything needs (a connection or the recorder) are read in one group
after each of its steps into a buffer; connections copy from those buffers. The recorder
(``cosim.master.recorder``) takes a row every ``record_every`` ticks: outputs as they are at
``t_n``, inputs as applied from ``t_n``; in real time a timer paces the ticks.

``Execution.run`` in named steps: ``_set_up`` and ``_start`` the slaves, ``_step_until`` the
stop tick (per tick: a row if due, the algorithm's tick of the due slaves through
``_step_slave``, the timer, the progress), a last row, then every slave's end; a failure
becomes ``_failure``'s SimulationError with the rows so far.
"""
from __future__ import annotations

import math
import time as wallclock
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from cosim.master.errors import InitializationError, SimulationError
from cosim.master.recorder import RealTimeTimer, Recorder, record_dtype
from cosim.master.slave import Slave, VariableGroup

ALGORITHMS = ("gauss-seidel", "jacobi")


@dataclass(frozen=True)
class Connection:
    """``target = factor * source + offset`` from one slave's output to another's input.

    Names are ``component.variable``.
    """

    source: str
    target: str
    factor: float = 1.0
    offset: float = 0.0


@dataclass
class RunReport:
    """What a finished run reports besides its results.

    Attributes
    ----------
    results : numpy structured array
        ``time`` (s) and one field per recorded ``component.variable``.
    ticks : int
        Base steps taken.
    wall_time_s : float
        Wall-clock duration of the stepping loop.
    step_wall_time_s : dict of str -> float
        Wall time spent inside each slave's `do_step`.
    exchange_wall_time_s : dict of str -> float
        Wall time spent in each slave's `get` and `set` during the loop (the FMU's own cost
        of reading and writing variables).
    overruns : int
        Real-time mode: base steps that finished later than the wall clock allowed.
    max_lateness_s : float
        Real-time mode: largest lag behind the wall clock.
    interrupted_at_s : float or None
        The time the run stopped at on a `StopRequest` (None: it ran to its stop time).
    """

    results: np.ndarray
    ticks: int
    wall_time_s: float
    step_wall_time_s: dict[str, float] = field(default_factory=dict)
    exchange_wall_time_s: dict[str, float] = field(default_factory=dict)
    overruns: int = 0
    max_lateness_s: float = 0.0
    interrupted_at_s: float | None = None


class StopRequest:
    """A request to stop a run at its current step, e.g. from a signal handler: `Execution.run`
    looks at ``requested`` before every tick (an attribute read, nothing more)."""

    def __init__(self) -> None:
        self.requested = False
        self.reason = ""

    def request(self, reason: str) -> None:
        if not self.requested:
            self.requested, self.reason = True, reason


def split_name(qualified: str) -> tuple[str, str]:
    """``"plant.pose[1]"`` -> ``("plant", "pose[1]")``."""
    component, dot, variable = qualified.partition(".")
    if not dot or not component or not variable:
        raise ValueError(f"{qualified!r} is not of the form component.variable")
    return component, variable


class _Binding:
    """A slave with its decimation, input sources and output buffer (internal)."""

    def __init__(self, slave: Slave, step_multiple: int):
        self.slave = slave
        self.name = slave.name
        self.step_multiple = step_multiple
        self.input_names: list[str] = []
        self.input_sources: list[tuple] = []  # ("link", binding, index, factor, offset) | ("signal", f)
        # input_sources compiled once resolved: ("copy", binding, start, stop) for a run of
        # plain links to consecutive outputs of one source, else ("source", input source)
        self.input_plan: list[tuple] = []
        self.output_names: list[str] = []
        self.input_group: VariableGroup | None = None
        self.output_group: VariableGroup | None = None
        self.input_values: list = []
        self.output_values: list = []
        self.outputs_stale = False  # stepped since its outputs were last read
        # outputs only the recorder needs: read at recording times only
        self.recorded_names: list[str] = []
        self.recorded_group: VariableGroup | None = None
        self.recorded_values: list = []
        self.recorded_stale = False
        self.sources: list[_Binding] = []  # bindings whose outputs feed this one
        self.step_wall_time_s = 0.0
        self.exchange_wall_time_s = 0.0

    def refresh_outputs(self) -> None:
        """Read the outputs if the slave stepped since they were last read."""
        if self.outputs_stale:
            started = wallclock.perf_counter()
            self.output_values = self.slave.get(self.output_group)
            self.exchange_wall_time_s += wallclock.perf_counter() - started
            self.outputs_stale = False

    def refresh_recorded(self) -> None:
        """Read the recorder-only outputs if the slave stepped since they were last read."""
        if self.recorded_stale:
            started = wallclock.perf_counter()
            self.recorded_values = self.slave.get(self.recorded_group)
            self.exchange_wall_time_s += wallclock.perf_counter() - started
            self.recorded_stale = False

    def output_index(self, variable: str) -> int:
        if variable not in self.output_names:
            self.output_names.append(variable)
        return self.output_names.index(variable)


class FixedStepAlgorithm:
    """Fixed-step stepping rule: which slaves step in a tick, in which order, seeing what.

    Parameters
    ----------
    kind : {"gauss-seidel", "jacobi"}
    order : sequence of str, optional
        Causal order of the components (default: the order they were added).
    initial_outputs : {"initialised", "zero"}
        What connected inputs see before a source's first step: its outputs after
        initialisation (default), or zero, as ``fmpy.ssp.simulate_ssp`` does (for
        cross-checks against it).
    """

    def __init__(self, kind: str = "gauss-seidel", order: Sequence[str] | None = None,
                 initial_outputs: str = "initialised"):
        if kind not in ALGORITHMS:
            raise ValueError(f"unknown algorithm {kind!r}; expected one of {ALGORITHMS}")
        if initial_outputs not in ("initialised", "zero"):
            raise ValueError(f"initial_outputs must be 'initialised' or 'zero', "
                             f"got {initial_outputs!r}")
        self.kind = kind
        self.order = list(order) if order is not None else None
        self.initial_outputs = initial_outputs

    def arrange(self, bindings: dict[str, _Binding]) -> list[_Binding]:
        """The bindings in stepping order."""
        if self.order is None:
            return list(bindings.values())
        unknown = [n for n in self.order if n not in bindings]
        missing = [n for n in bindings if n not in self.order]
        if unknown or missing:
            raise ValueError(f"order {self.order} does not list the components "
                             f"{list(bindings)} exactly once")
        return [bindings[n] for n in self.order]

    @staticmethod
    def schedule(ordered: list[_Binding]) -> list[list[_Binding]]:
        """The slaves due at each tick of one cycle (the least common multiple of the step
        multiples), in stepping order: tick ``n`` steps ``schedule[n % len(schedule)]``."""
        cycle = math.lcm(*(b.step_multiple for b in ordered)) if ordered else 1
        return [[b for b in ordered if k % b.step_multiple == 0] for k in range(cycle)]

    def do_tick(self, tick: int, base_step_s: float, due: list[_Binding],
                step: Callable[[_Binding, float, float], None]) -> None:
        """Step the slaves `due` at `tick` (from `schedule`); `step(binding, t_s, dt_s)` sets
        inputs and steps."""
        t_s = tick * base_step_s
        if self.kind == "gauss-seidel":
            for b in due:
                _apply_inputs(b, t_s)
                step(b, t_s, b.step_multiple * base_step_s)
        else:
            for b in due:
                _apply_inputs(b, t_s)
            for b in due:
                step(b, t_s, b.step_multiple * base_step_s)


def _compile_inputs(binding: _Binding) -> None:
    """Build ``binding.input_plan``: consecutive plain links (factor 1, offset 0) to
    consecutive outputs of one source become one slice copy of its output buffer."""
    plan: list[tuple] = []
    for source in binding.input_sources:
        if source[0] == "link" and source[3] == 1.0 and source[4] == 0.0:
            src, index = source[1], source[2]
            if plan and plan[-1][0] == "copy" and plan[-1][1] is src and plan[-1][3] == index:
                plan[-1] = ("copy", src, plan[-1][2], index + 1)
            else:
                plan.append(("copy", src, index, index + 1))
        else:
            plan.append(("source", source))
    binding.input_plan = plan


def _input_values(binding: _Binding, t_s: float) -> list:
    values: list = []
    for segment in binding.input_plan:
        if segment[0] == "copy":
            values += segment[1].output_values[segment[2]:segment[3]]
            continue
        source = segment[1]
        if source[0] == "link":
            _, src, index, factor, offset = source
            values.append(factor * src.output_values[index] + offset)
        else:
            values.append(sum(f(t_s) for f in source[1]))
    return values


def _apply_inputs(binding: _Binding, t_s: float) -> None:
    """Set the binding's inputs for the step from `t_s`; unchanged values are not re-sent
    (an FMU input keeps its value), which spares slow slaves half their set calls when a
    faster slave is fed by a slower one."""
    if binding.input_group is None:
        return
    for source in binding.sources:
        if source.outputs_stale:
            source.refresh_outputs()
    values = _input_values(binding, t_s)
    if values != binding.input_values:
        started = wallclock.perf_counter()
        binding.slave.set(binding.input_group, values)
        binding.exchange_wall_time_s += wallclock.perf_counter() - started
        binding.input_values = values


class Execution:
    """Owns slaves, connections, input signals and the recorder, and runs them.

    Parameters
    ----------
    base_step_s : float
        Duration of one tick, s; every slave's step is an integer multiple of it.

    Examples
    --------
    >>> from cosim.master.slave import MockSlave
    >>> ex = Execution(0.001)
    >>> ex.add_slave(MockSlave("a", outputs={"y": 1.0}), step_multiple=1)
    >>> ex.add_slave(MockSlave("b", inputs={"u": 0.0}), step_multiple=2)
    >>> ex.connect("a.y", "b.u")
    >>> ex.record(["b.u"])
    >>> report = ex.run(stop_tick=4)
    >>> report.results["b.u"].tolist()
    [1.0, 1.0, 1.0, 1.0, 1.0]
    """

    def __init__(self, base_step_s: float):
        if not base_step_s > 0.0:
            raise ValueError(f"base_step_s must be positive, got {base_step_s}")
        self.base_step_s = float(base_step_s)
        self._bindings: dict[str, _Binding] = {}
        self._parameters: dict[str, dict[str, object]] = {}
        self._drivers: dict[str, str] = {}  # target -> what drives it
        self._recorded: list[str] = []
        self._record_every = 1

    # -- building -----------------------------------------------------------------------------
    def add_slave(self, slave: Slave, step_multiple: int = 1,
                  parameters: dict[str, object] | None = None) -> None:
        """Add `slave`, stepping every `step_multiple` ticks, with start `parameters`."""
        if slave.name in self._bindings:
            raise ValueError(f"component {slave.name!r} added twice")
        if int(step_multiple) != step_multiple or step_multiple < 1:
            raise ValueError(f"{slave.name}: step_multiple must be a positive integer")
        self._bindings[slave.name] = _Binding(slave, int(step_multiple))
        self._parameters[slave.name] = dict(parameters or {})

    def _binding(self, name: str) -> _Binding:
        if name not in self._bindings:
            raise KeyError(f"no component {name!r}; components: {', '.join(self._bindings)}")
        return self._bindings[name]

    def _variable(self, qualified: str, causalities: tuple[str, ...]):
        component, variable = split_name(qualified)
        binding = self._binding(component)
        info = binding.slave.variables().get(variable)
        if info is None:
            raise KeyError(f"{component} has no variable {variable!r}")
        if info.causality not in causalities:
            raise ValueError(f"{qualified} has causality {info.causality}, "
                             f"expected {' or '.join(causalities)}")
        return binding, variable

    def _drive(self, target: str, source) -> None:
        binding, variable = self._variable(target, ("input",))
        if target in self._drivers:
            raise ValueError(f"{target} is driven twice ({self._drivers[target]} and {source})")
        self._drivers[target] = str(source)
        binding.input_names.append(variable)
        return binding

    def connect(self, source: str, target: str, factor: float = 1.0, offset: float = 0.0) -> None:
        """Connect output `source` to input `target` (``component.variable``)."""
        src, src_variable = self._variable(source, ("output",))
        dst = self._drive(target, source)
        dst.input_sources.append(("link", src, src.output_index(src_variable),
                                  float(factor), float(offset)))
        if src not in dst.sources:
            dst.sources.append(src)

    def add_signal(self, target: str, functions: Sequence[Callable[[float], float]]) -> None:
        """Drive input `target` with the sum of `functions` of time (s), evaluated per step."""
        dst = self._drive(target, "signal")
        dst.input_sources.append(("signal", list(functions)))

    def record(self, names: Sequence[str], every_ticks: int = 1) -> None:
        """Record the `names` (``component.variable``, inputs or outputs) every `every_ticks`.

        Call after the connections and signals are added (a driven input is recorded as
        applied, anything else as read back from the slave).
        """
        for qualified in names:
            binding, variable = self._variable(
                qualified, ("input", "output", "local", "parameter", "calculatedParameter"))
            if variable not in binding.input_names + binding.output_names + binding.recorded_names:
                # outputs, and inputs nothing drives (they keep their start value), are read
                binding.recorded_names.append(variable)
            self._recorded.append(qualified)
        self._record_every = int(every_ticks)

    # -- running ------------------------------------------------------------------------------
    def run(self, stop_tick: int, algorithm: FixedStepAlgorithm | None = None,
            start_time_s: float = 0.0, realtime: bool = False,
            progress: Callable[[int, int], None] | None = None,
            stop: StopRequest | None = None) -> RunReport:
        """Set up every slave, step until `stop_tick`, end every slave; return a `RunReport`.

        With `stop` requested the loop ends before its next tick: the report holds the rows
        so far (the last one at the tick it stopped at) and ``interrupted_at_s``.

        Raises
        ------
        InitializationError
            A slave failed while being set up or started (nothing stepped).
        SimulationError
            A slave failed; it carries the component, tick, time and the rows recorded so far.
        """
        algorithm = algorithm or FixedStepAlgorithm()
        ordered = algorithm.arrange(self._bindings)
        columns = self._record_columns()
        recorder = Recorder(record_dtype([(q, kind) for q, _, _, kind in columns]))
        timer = RealTimeTimer(self.base_step_s) if realtime else None
        report = RunReport(results=np.zeros(0), ticks=0, wall_time_s=0.0)
        self._start_time_s, self._tick = start_time_s, 0
        self._current = ordered[0] if ordered else None
        self._stepping = False
        stop = stop if stop is not None else StopRequest()
        try:
            self._set_up(ordered, start_time_s + stop_tick * self.base_step_s)
            self._start(ordered, algorithm)
            self._stepping = True
            accessors = self._accessors(columns)
            wall_start = wallclock.perf_counter()
            self._step_until(stop_tick, ordered, algorithm, recorder, accessors, timer, progress,
                             stop)
            if stop.requested:
                report.interrupted_at_s = start_time_s + self._tick * self.base_step_s
            recorder.append(self._row(start_time_s + self._tick * self.base_step_s, accessors,
                                      self._snapshot(ordered)))
            report.wall_time_s = wallclock.perf_counter() - wall_start
        except Exception as error:  # noqa: BLE001 - any failure ends the run, results kept
            raise self._failure(error, recorder) from error
        finally:
            for binding in ordered:
                binding.slave.end()
        report.results = recorder.results()
        report.ticks = self._tick
        if timer is not None:
            report.overruns, report.max_lateness_s = timer.overruns, timer.max_lateness_s
        report.step_wall_time_s = {b.name: b.step_wall_time_s for b in ordered}
        report.exchange_wall_time_s = {b.name: b.exchange_wall_time_s for b in ordered}
        return report

    def _set_up(self, ordered: list[_Binding], stop_time_s: float) -> None:
        """Every slave's setup with its start parameters."""
        for binding in ordered:
            self._current = binding
            binding.slave.setup(self._start_time_s, stop_time_s, self._parameters[binding.name])

    def _start(self, ordered: list[_Binding], algorithm: FixedStepAlgorithm) -> None:
        """Resolve every slave's groups, start it, read its first values; plan the inputs."""
        for binding in ordered:
            self._current = binding
            self._resolve(binding)
            binding.slave.start()
            if binding.output_group is not None:
                binding.output_values = binding.slave.get(binding.output_group)
                if algorithm.initial_outputs == "zero":
                    binding.output_values = [type(v)(0) for v in binding.output_values]
            if binding.recorded_group is not None:
                binding.recorded_values = binding.slave.get(binding.recorded_group)
            if binding.input_group is not None:
                binding.input_values = binding.slave.get(binding.input_group)
        for binding in ordered:
            _compile_inputs(binding)

    def _step_slave(self, binding: _Binding, t_s: float, dt_s: float) -> None:
        """One slave's do_step from ``t_s`` (relative to the start), timed; its outputs marked
        stale: they are read when a consumer or the recorder needs them, not after every step
        (a slave stepping faster than its readers is read only as often as they)."""
        self._current = binding
        started = wallclock.perf_counter()
        binding.slave.do_step(self._start_time_s + t_s, dt_s)
        binding.step_wall_time_s += wallclock.perf_counter() - started
        binding.outputs_stale = binding.output_group is not None
        binding.recorded_stale = binding.recorded_group is not None

    def _step_until(self, stop_tick: int, ordered: list[_Binding],
                    algorithm: FixedStepAlgorithm, recorder: Recorder, accessors,
                    timer: RealTimeTimer | None,
                    progress: Callable[[int, int], None] | None, stop: StopRequest) -> None:
        """The stepping loop: per tick a row if due, the due slaves, the pacing, the progress;
        it ends before a tick once `stop` is requested."""
        h = self.base_step_s
        schedule = algorithm.schedule(ordered)
        cycle = len(schedule)
        progress_every = max(1, stop_tick // 100)
        if timer is not None:
            timer.start()
        while self._tick < stop_tick and not stop.requested:
            tick = self._tick
            record_now = tick % self._record_every == 0
            if record_now:
                outputs = self._snapshot(ordered)
            algorithm.do_tick(tick, h, schedule[tick % cycle], self._step_slave)
            if record_now:
                recorder.append(self._row(self._start_time_s + tick * h, accessors, outputs))
            self._tick = tick = tick + 1
            if timer is not None:
                timer.wait(tick)
            if progress is not None and tick % progress_every == 0:
                progress(tick, stop_tick)

    def _failure(self, error: Exception,
                 recorder: Recorder) -> SimulationError | InitializationError:
        """The SimulationError of a run that `error` ended: where, why (with the FMU's last
        log lines) and the rows recorded so far; an InitializationError if no slave had
        stepped yet (the FMU's own log lines name the parameter it refused)."""
        current = self._current
        reason = f"{type(error).__name__}: {error}"
        log = getattr(current.slave, "last_log", None) if current is not None else None
        if not self._stepping:
            said = "; ".join(line for line in (log() if log is not None else "").splitlines()
                             if line.startswith("[") and "] Traceback" not in line)
            return InitializationError(current.name if current else "?", said or reason)
        if log is not None and log():
            reason += "\nlast FMU log messages:\n" + log()
        return SimulationError(current.name if current else "?", self._tick,
                               self._start_time_s + self._tick * self.base_step_s, reason,
                               results=recorder.results())

    def _resolve(self, binding: _Binding) -> None:
        if binding.input_names:
            binding.input_group = binding.slave.group(binding.input_names)
            # the group orders by type: put the sources in the same order
            by_name = dict(zip(binding.input_names, binding.input_sources))
            binding.input_names = list(binding.input_group.names)
            binding.input_sources = [by_name[n] for n in binding.input_names]
        if binding.recorded_names:
            binding.recorded_group = binding.slave.group(binding.recorded_names)
            binding.recorded_names = list(binding.recorded_group.names)
        if binding.output_names:
            binding.output_group = binding.slave.group(binding.output_names)
            permutation = [binding.output_names.index(n) for n in binding.output_group.names]
            binding.output_names = list(binding.output_group.names)
            for other in self._bindings.values():
                other.input_sources = [
                    ("link", s[1], permutation.index(s[2]), s[3], s[4])
                    if s[0] == "link" and s[1] is binding else s for s in other.input_sources]

    def _record_columns(self) -> list[tuple[str, str, str, str]]:
        columns = []
        for qualified in self._recorded:
            component, variable = split_name(qualified)
            info = self._bindings[component].slave.variables()[variable]
            columns.append((qualified, component, variable, info.type))
        return columns

    def _accessors(self, columns) -> list[tuple[int, str, int]]:
        """Per recorded column: (0 input | 1 output | 2 recorder-only output, component,
        index into that value list)."""
        accessors = []
        for _, component, variable, _ in columns:
            binding = self._bindings[component]
            for kind, names in enumerate((binding.input_names, binding.output_names,
                                          binding.recorded_names)):
                if variable in names:
                    accessors.append((kind, component, names.index(variable)))
                    break
        return accessors

    @staticmethod
    def _snapshot(ordered: list[_Binding]) -> dict[str, tuple[list, list]]:
        """Every binding's current (outputs, recorder-only outputs), read if stale."""
        for binding in ordered:
            binding.refresh_outputs()
            binding.refresh_recorded()
        return {b.name: (b.output_values, b.recorded_values) for b in ordered}

    def _row(self, t_s: float, accessors, snapshot: dict[str, tuple[list, list]]) -> tuple:
        """A row: outputs from `snapshot` (taken at ``t_s``), inputs as applied from ``t_s``."""
        bindings = self._bindings
        return (t_s,) + tuple(bindings[c].input_values[i] if kind == 0 else
                              snapshot[c][kind - 1][i] for kind, c, i in accessors)
