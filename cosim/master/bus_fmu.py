"""A thin driver for DynamixelBus.fmu on its own: set parameters by name, step, read by name.

Used by the bus tests and ``rss6 bench bus``; the co-simulation master drives the same FMU
through its generic slave interface instead.

Examples
--------
>>> with BusDriver({"read_mode": "read"}) as bus:          # doctest: +SKIP
...     bus.set("dxl_present_position[1]", 3000)
...     bus.step(0.002)
...     bus.get("position[1]")
"""
from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any, Mapping

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import printLogMessage
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from cosim.master.paths import FMU_BUILD_DIR

BUS_FMU = FMU_BUILD_DIR / "DynamixelBus.fmu"


class BusVariableError(KeyError):
    """A variable name the bus FMU does not have."""


class BusDriver:
    """DynamixelBus.fmu instantiated, parameterised and initialised, ready to step.

    Parameters
    ----------
    parameters : mapping, optional
        ``{"fault_loss_rate": 0.1, "read_mode": "read", ...}`` set before initialization.
    inputs : mapping, optional
        Initial inputs (e.g. ``dxl_present_position[1]``), set before the start-up read.
    fmu : Path, optional
        The FMU file, ``fmus/build/DynamixelBus.fmu`` by default.
    log : list, optional
        If given, log messages ``(status, message)`` are appended to it instead of printed.
    """

    def __init__(self, parameters: Mapping[str, Any] | None = None,
                 inputs: Mapping[str, Any] | None = None, fmu: Path | None = None,
                 log: list | None = None):
        self.fmu = Path(fmu or BUS_FMU)
        self._tmp = tempfile.TemporaryDirectory(prefix="rss6-bus-")
        self.model_description = read_model_description(str(self.fmu))
        self._variables = {v.name: v for v in self.model_description.modelVariables}
        self.slave = FMU2Slave(guid=self.model_description.guid,
                               unzipDirectory=extract(str(self.fmu), self._tmp.name),
                               modelIdentifier=self.model_description.coSimulation.modelIdentifier,
                               instanceName="bus")
        self.log = log
        self.time_s = 0.0
        self.steps = 0
        self.slave.instantiate(callbacks=self._callbacks(), loggingOn=log is not None)
        try:
            self.slave.setupExperiment(startTime=0.0)
            self.slave.enterInitializationMode()
            for name, value in {**(parameters or {}), **(inputs or {})}.items():
                self.set(name, value)
            self.slave.exitInitializationMode()
        except Exception:
            self.slave.freeInstance()
            self.slave = None
            self._tmp.cleanup()
            raise

    def _callbacks(self) -> fmi2CallbackFunctions:
        # No fmpy logger proxy: it keeps ONE process-wide Python callback, which would
        # dangle after this driver is gone. The shared adaptor (fmus/common) sends fully
        # formatted messages with '%' doubled, so undoing that is all the formatting needed.
        def logger(component, instance_name, status, category, message):
            message = message.replace(b"%%", b"%")
            if self.log is None:
                printLogMessage(component, instance_name, status, category, message)
            else:
                self.log.append((status, message.decode("utf-8", "replace")))

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._keep_alive = callbacks
        return callbacks

    def variable(self, name: str):
        try:
            return self._variables[name]
        except KeyError:
            raise BusVariableError(f"{name}: no such variable in {self.fmu.name}") from None

    def set(self, name: str, value: Any) -> None:
        variable = self.variable(name)
        setter = getattr(self.slave, f"set{variable.type}")
        setter([variable.valueReference], [value])

    def get(self, name: str) -> Any:
        variable = self.variable(name)
        return getattr(self.slave, f"get{variable.type}")([variable.valueReference])[0]

    def get_array(self, name: str, count: int = 6) -> list:
        return [self.get(f"{name}[{i + 1}]") for i in range(count)]

    def set_array(self, name: str, values) -> None:
        for i, value in enumerate(values):
            self.set(f"{name}[{i + 1}]", value)

    def step(self, step_s: float) -> None:
        """One doStep from the current time; time is start + n * h, never accumulated."""
        self.slave.doStep(self.time_s, step_s)
        self.steps += 1
        self.time_s = self.steps * step_s

    def close(self) -> None:
        if self.slave is not None:
            try:
                self.slave.terminate()
            finally:
                self.slave.freeInstance()
                self.slave = None
                self._tmp.cleanup()

    def __enter__(self) -> "BusDriver":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
