"""`rss6 bench bus`: Protocol 1.0 codec rate (native loop) and DynamixelBus.fmu doStep time.

Figures
-------
codec_packets_per_s
    SYNC_WRITEs of six goal positions encoded, parsed and interpreted per second by the
    native loop ``build/bin/dxl_bench_codec`` (one core). Target: >= 1e6.
dostep_us, dostep_read_mode_us
    Median wall time of one ``fmi2DoStep`` of DynamixelBus.fmu through fmpy, six servos,
    sim mode, step = control period (bulk read; per-servo read).
trivial_dostep_us
    The same for Trivial.fmu: what fmpy and the shared adaptor cost on their own.
cycle_time_s, cycle_fits_period
    Bus time of one default cycle and whether it fits the control period.
serial_cycle_us
    Median measured ``cycle_time`` of DynamixelBus.fmu in serial mode over a pty against
    ``rss6 virtual-robot --no-plant`` in its own process: one bus cycle, the SYNC_WRITE of
    six goals and the BULK_READs of both register groups (12 status packets), host to servo
    end and back, without a plant.
virtual_robot_realtime_factor
    Plant seconds per wall second of the virtual robot with the default plant in lock-step,
    fed the bytes of bus cycles as fast as it answers (in-process, no pty).
"""
from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.master.bus_fmu import BusDriver
from cosim.master.paths import BUILD_DIR, FMU_BUILD_DIR

CODEC_BENCH = BUILD_DIR / "bin" / "dxl_bench_codec"
CODEC_TARGET_PACKETS_PER_S = 1e6


class BenchError(RuntimeError):
    """A benchmark binary is missing or misbehaved."""


def codec_rate(n_packets: int) -> float:
    """Packets per second of the native encode + decode loop."""
    if not CODEC_BENCH.exists():
        raise BenchError(f"{CODEC_BENCH}: not built (run `make setup`)")
    output = subprocess.run([str(CODEC_BENCH), str(n_packets)], capture_output=True, text=True,
                            check=True).stdout.split()
    figures = dict(zip(output[::2], output[1::2]))
    if int(figures["decoded"]) != n_packets:
        raise BenchError(f"{CODEC_BENCH}: decoded {figures['decoded']} of {n_packets} packets")
    return float(figures["packets_per_s"])


def _median_step_us(do_step, step_s: float, n_steps: int) -> float:
    durations = []
    for k in range(n_steps):
        start = time.perf_counter()
        do_step(k * step_s, step_s)
        durations.append(time.perf_counter() - start)
    return 1e6 * statistics.median(durations)


def bus_dostep_us(parameters: dict, n_steps: int) -> tuple[float, float, float]:
    """(median doStep µs, cycle time s, control period s) of DynamixelBus.fmu."""
    with BusDriver(parameters) as bus:
        period_s = bus.get("control_period")
        bus.set_array("goal_position", [0.1, -0.1, 0.2, -0.2, 0.3, -0.3])
        step_us = _median_step_us(bus.slave.doStep, period_s, n_steps)
        return step_us, bus.get("cycle_time"), period_s


def trivial_dostep_us(step_s: float, n_steps: int) -> float:
    """Median doStep µs of Trivial.fmu, the adaptor-overhead baseline."""
    fmu = FMU_BUILD_DIR / "Trivial.fmu"
    description = read_model_description(str(fmu))
    with tempfile.TemporaryDirectory(prefix="rss6-trivial-") as tmp:
        slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(fmu), tmp),
                          modelIdentifier=description.coSimulation.modelIdentifier,
                          instanceName="trivial")
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        try:
            return _median_step_us(slave.doStep, step_s, n_steps)
        finally:
            slave.terminate()
            slave.freeInstance()


def serial_cycle_us(n_cycles: int) -> float:
    """Median serial-mode cycle time (µs) against a plant-less virtual robot on a pty."""
    with tempfile.TemporaryDirectory(prefix="rss6-bench-serial-") as tmp:
        link = str(Path(tmp) / "robot")
        process = subprocess.Popen([sys.executable, "-m", "rss6.cli", "virtual-robot", "--link",
                                    link, "--no-plant", "--lockstep"], stdout=subprocess.PIPE,
                                   stderr=subprocess.DEVNULL, text=True)
        try:
            if not process.stdout.readline().startswith("/dev/"):
                raise BenchError("rss6 virtual-robot --no-plant did not start")
            with BusDriver({"serial_mode": True, "serial_device": link,
                            "serial_timeout": 0.5}) as bus:
                period_s = bus.get("control_period")
                cycles_s = []
                for k in range(n_cycles):
                    bus.slave.doStep(k * period_s, period_s)
                    cycles_s.append(bus.get("cycle_time"))
                if bus.get("error_count"):
                    raise BenchError(f"serial cycles had {bus.get('error_count')} failed replies")
        finally:
            process.terminate()
            process.wait(timeout=30)
    return 1e6 * statistics.median(cycles_s)


def virtual_robot_realtime_factor(n_cycles: int) -> float:
    """Plant time over wall time of the lock-step virtual robot, default plant."""
    from cosim.virtual_robot import PlantServos, VirtualRobot, make_servos, plant_setup
    from models.mx64_firmware import BROADCAST_ID, BULK_READ, SYNC_WRITE, instruction_packet
    from models.params import load_robot

    robot = load_robot()
    ids = list(robot["servo.ids"])
    plant = PlantServos(FMU_BUILD_DIR / "Rss6Plant.fmu", plant_setup(None))
    try:
        end = VirtualRobot(make_servos(ids, robot["bus.baud_rate_bps"], robot["bus.return_delay_s"]),
                           plant, True, robot["bus.control_period_s"])
        goals = [s.value("present_position") for s in end.bus.servos]
        cycle = instruction_packet(BROADCAST_ID, SYNC_WRITE, bytes([30, 2]) + b"".join(
            bytes([i, g & 0xFF, g >> 8]) for i, g in zip(ids, goals)))
        for address, length in ((36, 6), (68, 2)):
            cycle += instruction_packet(BROADCAST_ID, BULK_READ, bytes([0]) + b"".join(
                bytes([length, i, address]) for i in ids))
        start = time.perf_counter()
        for _ in range(n_cycles):
            end.receive(cycle, 0.0)
        wall_s = time.perf_counter() - start
        return plant.time_s / wall_s
    finally:
        plant.end()


def measure(args) -> dict:
    n_packets = 300_000 if args.quick else 3_000_000
    n_steps = 500 if args.quick else 5_000
    rate = codec_rate(n_packets)
    bulk_us, cycle_s, period_s = bus_dostep_us({}, n_steps)
    read_us, _, _ = bus_dostep_us({"read_mode": "read"}, n_steps)
    return {
        "codec_packets_per_s": rate,
        "codec_target_met": rate >= CODEC_TARGET_PACKETS_PER_S,
        "dostep_us": bulk_us,
        "dostep_read_mode_us": read_us,
        "trivial_dostep_us": trivial_dostep_us(period_s, n_steps),
        "cycle_time_s": cycle_s,
        "cycle_fits_period": cycle_s <= period_s,
        "serial_cycle_us": serial_cycle_us(200 if args.quick else 2000),
        "virtual_robot_realtime_factor": virtual_robot_realtime_factor(100 if args.quick else 1000),
        "codec_packets": n_packets,
        "dostep_steps": n_steps,
    }
