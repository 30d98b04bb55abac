"""Slaves: one co-simulation component each, behind one small interface.

A slave is ``setup / start / do_step(t_s, dt_s) / get / set / end`` (libcosim's life cycle).
Variables are read and written in *groups* resolved once (`Slave.group`), so a step costs one
FMI call per variable type, not one per variable. `FmuSlave` wraps fmpy's FMU2Slave;
`Fmu3Slave` the same for FMI 3.0 (`FmuSlave` gives one for an FMI 3.0 FMU);
`MockSlave` is built from Python callables and lets the algorithm be tested with no FMU.
"""
from __future__ import annotations

import atexit
import collections
import ctypes
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

from cosim.master._fmi_calls import TypeCall

VARIABLE_TYPES = ("Real", "Integer", "Boolean", "String")
# FMI 3.0 and enumeration types under the FMI 2.0 names the master and the contracts use
_TYPE_NAMES = {"Float64": "Real", "Int32": "Integer", "Enumeration": "Integer"}


@dataclass(frozen=True)
class VariableInfo:
    """What the master needs to know about one variable of a slave.

    Parameters
    ----------
    name : str
        FMI name, e.g. ``position[1]``.
    type : str
        ``Real``, ``Integer``, ``Boolean`` or ``String``.
    causality : str
        ``input``, ``output``, ``parameter``, ``local``, ...
    unit : str or None
        Declared unit (Real only).
    description : str or None
        The variable's description (a register's unit is its bracketed last word).
    value_reference : int
        FMI value reference (mock slaves number their variables).
    """

    name: str
    type: str
    causality: str
    unit: str | None = None
    value_reference: int = 0
    description: str | None = None


class VariableGroup:
    """Variables of one slave resolved once, ordered by type (Real, Integer, Boolean, String).

    ``names`` is the order of the value lists that `Slave.get` returns and `Slave.set` takes.
    """

    def __init__(self, variables: Sequence[VariableInfo]):
        ordered = sorted(variables, key=lambda v: VARIABLE_TYPES.index(v.type))
        self.names = tuple(v.name for v in ordered)
        self.slices: dict[str, slice] = {}
        self.value_references: dict[str, list[int]] = {}
        start = 0
        for kind in VARIABLE_TYPES:
            refs = [v.value_reference for v in ordered if v.type == kind]
            if refs:
                self.slices[kind] = slice(start, start + len(refs))
                self.value_references[kind] = refs
                start += len(refs)

        self.strings = "String" in self.value_references
        self.fmi_calls: list | None = None  # FmuSlave's per-type calls

    def __len__(self) -> int:
        return len(self.names)


class Slave:
    """Interface of a co-simulation component (see module docstring)."""

    name: str

    def variables(self) -> dict[str, VariableInfo]:
        """All variables by name."""
        raise NotImplementedError

    def group(self, names: Sequence[str]) -> VariableGroup:
        """Resolve `names` once into a group for `get` and `set`; unknown names raise KeyError."""
        table = self.variables()
        missing = [n for n in names if n not in table]
        if missing:
            raise KeyError(f"{self.name} has no variable(s) {', '.join(missing)}")
        return VariableGroup([table[n] for n in names])

    def setup(self, start_time_s: float, stop_time_s: float,
              parameters: Mapping[str, object]) -> None:
        """Instantiate and enter initialisation with `parameters` (name -> value) applied."""
        raise NotImplementedError

    def start(self) -> None:
        """Leave initialisation; outputs are valid afterwards."""
        raise NotImplementedError

    def do_step(self, t_s: float, dt_s: float) -> None:
        """Advance from `t_s` by `dt_s`."""
        raise NotImplementedError

    def get(self, group: VariableGroup) -> list:
        """Values of `group`, in ``group.names`` order."""
        raise NotImplementedError

    def set(self, group: VariableGroup, values: Sequence) -> None:
        """Write `values` (``group.names`` order) to the slave's variables."""
        raise NotImplementedError

    def end(self) -> None:
        """Terminate and release everything; safe to call after a failure."""
        raise NotImplementedError


class MockSlave(Slave):
    """A slave made of Python callables, for algorithm tests with no FMU.

    Parameters
    ----------
    name : str
        Component name.
    inputs, outputs : mapping of name -> initial value
        The type follows the Python type of the initial value (float, int, bool).
    step : callable(t_s, dt_s, inputs: dict) -> dict, optional
        Called by `do_step`; returns new output values (a subset is fine).
    calls : list, optional
        If given, ``(name, t_s, dt_s)`` is appended on every step (to test ordering).
    """

    def __init__(self, name: str, inputs: Mapping[str, object] | None = None,
                 outputs: Mapping[str, object] | None = None,
                 step: Callable[[float, float, dict], Mapping[str, object]] | None = None,
                 calls: list | None = None):
        self.name = name
        self.values: dict[str, object] = {}
        self._variables: dict[str, VariableInfo] = {}
        for causality, table in (("input", inputs or {}), ("output", outputs or {})):
            for var_name, value in table.items():
                kind = ("Boolean" if isinstance(value, bool) else
                        "Integer" if isinstance(value, int) else
                        "String" if isinstance(value, str) else "Real")
                self._variables[var_name] = VariableInfo(var_name, kind, causality, None,
                                                         len(self._variables))
                self.values[var_name] = value
        self._step = step
        self.calls = calls
        self.parameters: dict[str, object] = {}
        self.ended = False

    def variables(self) -> dict[str, VariableInfo]:
        return self._variables

    def setup(self, start_time_s, stop_time_s, parameters):
        self.parameters = dict(parameters)

    def start(self):
        pass

    def do_step(self, t_s, dt_s):
        if self.calls is not None:
            self.calls.append((self.name, t_s, dt_s))
        if self._step is not None:
            inputs = {n: self.values[n] for n, v in self._variables.items()
                      if v.causality == "input"}
            self.values.update(self._step(t_s, dt_s, inputs))

    def get(self, group):
        return [self.values[n] for n in group.names]

    def set(self, group, values):
        self.values.update(zip(group.names, values))

    def end(self):
        self.ended = True


_KIND_CODES = {"Real": 0, "Integer": 1, "Boolean": 2}     # cosim.master._fmi_calls.TypeCall's kind
_GET = {kind: f"fmi2Get{kind}" for kind in _KIND_CODES}
_SET = {kind: f"fmi2Set{kind}" for kind in _KIND_CODES}
_FMI2_WARNING = 1
_FMI2_TRUE = ctypes.c_int(1)


def _raise_failed(function: str, status: int) -> None:
    """fmpy's rule for a failed call (any status worse than fmi2Warning), its exception."""
    from fmpy.fmi1 import FMICallException
    raise FMICallException(function=function, status=status)


class FmuSlave(Slave):
    """An FMI 2.0 co-simulation FMU driven through fmpy's FMU2Slave.

    Parameters
    ----------
    name : str
        Instance name (the component's name in the system).
    fmu_path : Path
        The `.fmu` file.
    log_lines : int
        How many of the FMU's last log messages to keep for error reports.
    """

    def __new__(cls, name: str, fmu_path: Path, log_lines: int = 20):
        if cls is FmuSlave and _fmi_version(Path(fmu_path)).startswith("3"):
            cls = Fmu3Slave
        return super().__new__(cls)

    def __init__(self, name: str, fmu_path: Path, log_lines: int = 20):
        from fmpy import read_model_description

        self.name = name
        self.fmu_path = Path(fmu_path)
        self.model_description = read_model_description(str(self.fmu_path), validate=False)
        if self.model_description.coSimulation is None:
            raise ValueError(f"{self.fmu_path} does not support co-simulation")
        self._variables = {
            v.name: VariableInfo(v.name, _TYPE_NAMES.get(v.type, v.type),
                                 v.causality, v.unit if v.unit is not None else
                                 (v.declaredType.unit if v.declaredType is not None else None),
                                 v.valueReference, v.description)
            for v in self.model_description.modelVariables}
        self.log: collections.deque[str] = collections.deque(maxlen=log_lines)
        self._unzip_dir: str | None = None
        self._fmu = None
        self._failed = False

    def variables(self):
        return self._variables

    # -- life cycle ---------------------------------------------------------------------------
    def setup(self, start_time_s, stop_time_s, parameters):
        from fmpy.fmi2 import FMU2Slave

        self._unzip_dir = _extracted(self.fmu_path)
        self._fmu = FMU2Slave(guid=self.model_description.guid, unzipDirectory=self._unzip_dir,
                              modelIdentifier=self.model_description.coSimulation.modelIdentifier,
                              instanceName=self.name)
        self._callbacks = self._make_callbacks()
        self._fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        # doStep of every step without fmpy's per-call Python wrapper: a function object
        # with no argtypes on fmpy's own library handle (a second CDLL would dlopen the
        # library again and keep it loaded after fmpy's freeInstance), called with ctypes
        # objects as arguments (no conversion: about half the cost of fmpy's typed call).
        # get and set go through the per-type C calls (`_calls`).
        library = self._fmu.dll
        self._do_step = library._FuncPtr(("fmi2DoStep", library))
        self._component = ctypes.c_void_p(self._fmu.component)
        self._step_start, self._step_size = ctypes.c_double(), ctypes.c_double()
        self._fmu.setupExperiment(startTime=start_time_s, stopTime=stop_time_s)
        if parameters:
            group = self.group(list(parameters))
            self.set(group, [parameters[name] for name in group.names])
        self._fmu.enterInitializationMode()

    def start(self):
        self._fmu.exitInitializationMode()

    def do_step(self, t_s, dt_s):
        try:
            self._step_start.value, self._step_size.value = t_s, dt_s
            status = self._do_step(self._component, self._step_start, self._step_size,
                                   _FMI2_TRUE)
            if status > _FMI2_WARNING:
                _raise_failed("fmi2DoStep", status)
        except Exception:
            self._failed = True
            raise

    def end(self):
        fmu, self._fmu = self._fmu, None
        # An instance whose step failed is left allocated and loaded: pythonfmu 0.7.0
        # corrupts the heap when an instance is freed after its Python raised. Others are
        # freed and their library unloaded now, while the interpreter is alive (a
        # pythonfmu library stays loaded whatever is done, see `_extracted`).
        if fmu is not None and not self._failed:
            for call in (fmu.terminate, fmu.freeInstance):
                try:
                    call()
                except Exception:  # noqa: BLE001 - an FMU in error may refuse both
                    pass
        self._unzip_dir = None

    # -- values -------------------------------------------------------------------------------
    def _calls(self, group: VariableGroup) -> list:
        """Per type but String: (a `cosim.master._fmi_calls.TypeCall` on this FMU's get and set
        function of the type, the type's first position in the group's values); built once
        and kept on `group` (a group belongs to the slave that made it)."""
        calls = group.fmi_calls
        if calls is None:
            def address(name: str) -> int:
                return ctypes.cast(getattr(self._fmu.dll, name), ctypes.c_void_p).value

            calls = group.fmi_calls = [
                (TypeCall(address(_GET[kind]), address(_SET[kind]), self._fmu.component, refs,
                          _KIND_CODES[kind]),
                 group.slices[kind].start, kind)
                for kind, refs in group.value_references.items() if kind != "String"]
        return calls

    def get(self, group):
        values: list = []
        for call, _, kind in group.fmi_calls or self._calls(group):
            status = call.read(values)         # a read makes the next write send again
            if status > _FMI2_WARNING:
                _raise_failed(_GET[kind], status)
        if group.strings:
            values.extend(s.decode("utf-8") if isinstance(s, bytes) else s
                          for s in self._fmu.getString(group.value_references["String"]))
        return values

    def set(self, group, values):
        """Write `values`; a type whose values equal those its last `set` sent is skipped
        (an FMU input keeps its value), so a group that changed in one type costs one call.
        Conversions: Real float(v); Integer an int as it is, anything else rounded half to
        even; Boolean the truth of v, of a string "1", "true", "yes" or "on"."""
        values = values if type(values) is list else list(values)
        for call, start, kind in group.fmi_calls or self._calls(group):
            status = call.write(values, start)  # -1: unchanged, not sent
            if status > _FMI2_WARNING:
                _raise_failed(_SET[kind], status)
        if group.strings:
            self._fmu.setString(group.value_references["String"],
                                [str(v) for v in values[group.slices["String"]]])

    # -- logging ------------------------------------------------------------------------------
    def _make_callbacks(self):
        _LOGS[self.name] = self.log
        return _shared_callbacks()

    def last_log(self) -> str:
        """The FMU's last log messages, one per line (for error reports)."""
        return "\n".join(self.log)


def _as_kind(kind: str, value):
    """`FmuSlave.set`'s conversions (cosim/master/fmi_calls.c) in Python, for the FMI 3.0 calls."""
    if kind == "Real":
        return float(value)
    if kind == "Integer":
        return value if type(value) is int else round(float(value))
    if kind == "Boolean":
        if isinstance(value, str):
            return value.strip().lower() in ("1", "true", "yes", "on")
        return bool(value)
    return str(value)


class Fmu3Slave(FmuSlave):
    """An FMI 3.0 co-simulation FMU through fmpy's FMU3Slave (`FmuSlave` makes one when the
    FMU says fmiVersion 3.0). The same life cycle, groups, value conversions and log; the
    variables' FMI 3.0 types are named as FMI 2.0's (Float64 Real, Int32 Integer), so a
    role's contract reads the same in both builds (docs/contracts.md). get and set go
    through fmpy's typed calls, one per type and group."""

    _CALLS = {"Real": ("getFloat64", "setFloat64"), "Integer": ("getInt32", "setInt32"),
              "Boolean": ("getBoolean", "setBoolean"), "String": ("getString", "setString")}

    def setup(self, start_time_s, stop_time_s, parameters):
        from fmpy.fmi3 import FMU3Slave

        self._unzip_dir = _extracted(self.fmu_path)
        self._fmu = FMU3Slave(guid=self.model_description.guid, unzipDirectory=self._unzip_dir,
                              modelIdentifier=self.model_description.coSimulation.modelIdentifier,
                              instanceName=self.name)

        def log_message(environment, status, category, message):
            self.log.append(f"[{(category or b'').decode('utf-8', 'replace')}] "
                            f"{(message or b'').decode('utf-8', 'replace')}")

        self._fmu.instantiate(loggingOn=True, logMessage=log_message)
        if parameters:
            group = self.group(list(parameters))
            self.set(group, [parameters[name] for name in group.names])
        self._fmu.enterInitializationMode(startTime=start_time_s, stopTime=stop_time_s)

    def do_step(self, t_s, dt_s):
        try:
            self._fmu.doStep(t_s, dt_s)
        except Exception:
            self._failed = True
            raise

    def get(self, group):
        values: list = []
        for kind, refs in group.value_references.items():
            got = getattr(self._fmu, self._CALLS[kind][0])(refs)
            values.extend(v.decode("utf-8") if isinstance(v, bytes) else v for v in got)
        return values

    def set(self, group, values):
        values = list(values)
        for kind, refs in group.value_references.items():
            getattr(self._fmu, self._CALLS[kind][1])(
                refs, [_as_kind(kind, v) for v in values[group.slices[kind]]])


def _fmi_version(fmu_path: Path) -> str:
    """The fmiVersion attribute of an FMU's model description."""
    import xml.etree.ElementTree as ElementTree
    import zipfile

    with zipfile.ZipFile(fmu_path) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    return root.get("fmiVersion", "")


# One extraction per FMU file (as it is on disk) and process, removed at exit: pythonfmu
# 0.7.0's library never unloads (its interpreter thread holds it), so a new extraction per
# run loaded one more copy of the plant's library per run, for the rest of the process.
_EXTRACTIONS: dict[tuple, str] = {}


def _extracted(fmu_path: Path) -> str:
    """The folder `fmu_path` is extracted to in this process (extracted on first use)."""
    from fmpy import extract

    path = Path(fmu_path).resolve()
    stat = path.stat()
    key = (str(path), stat.st_size, stat.st_mtime_ns)
    if key not in _EXTRACTIONS:
        _EXTRACTIONS[key] = extract(str(path))
    return _EXTRACTIONS[key]


@atexit.register
def _at_exit() -> None:
    _finalize_pythonfmu_libraries()
    for folder in _EXTRACTIONS.values():
        shutil.rmtree(folder, ignore_errors=True)
    _EXTRACTIONS.clear()


def _finalize_pythonfmu_libraries() -> None:
    """Release the interpreter state of every loaded pythonfmu library now, while Python runs.

    pythonfmu 0.7.0 keeps it in a static shared pointer and also releases it from a library
    destructor (`finalizePythonInterpreter`, exported). At process exit the C++ static
    destructors run first and free it, then the library destructor releases the freed block
    again (valgrind: invalid read in finalizePythonInterpreter of a block freed in
    __run_exit_handlers): a write into freed memory in every process that ran a pythonfmu
    FMU, seen as "free(): corrupted unsorted chunks" or "corrupted double-linked list" when
    a Dask worker or a test process exited. Calling it here first leaves both exit-time
    releases an empty pointer. The libraries are found by their FMU path in the process's
    mappings (fmpy's own runs load their copies too) and opened without loading.
    """
    try:
        with open("/proc/self/maps") as maps:
            paths = {line.split(None, 5)[5].strip().removesuffix(" (deleted)")
                     for line in maps if "/binaries/linux64/" in line}
    except OSError:
        return
    for path in paths:
        try:
            library = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_NOW)
        except OSError:
            continue
        finalize = getattr(library, "finalizePythonInterpreter", None)
        if finalize is not None:
            finalize()


# fmpy's native logger proxy keeps one Python logger for the whole process, so messages are
# routed to each slave's log by instance name.
_LOGS: dict[str, collections.deque] = {}
_CALLBACKS = []


def _shared_callbacks():
    """The process-wide FMI 2 callbacks (logger, memory), built once."""
    if not _CALLBACKS:
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

        def logger(component_environment, instance_name, status, category, message):
            name = instance_name.decode("utf-8", "replace") if instance_name else ""
            text = message.decode("utf-8", "replace") if message else ""
            kind = category.decode("utf-8", "replace") if category else ""
            if name in _LOGS:
                _LOGS[name].append(f"[{kind}] {text}")

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(callbacks))
        except Exception:  # noqa: BLE001 - without the proxy, messages arrive unformatted
            pass
        _CALLBACKS.append(callbacks)
    return _CALLBACKS[0]
