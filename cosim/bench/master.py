"""`rss6 bench cosim`: real-time factor and master overhead on track_circle, and our master
against fmpy's own SSP simulation.

Figures:

- ``realtime_factor``: simulated / wall time of `track_circle` (10 s; 2 s with ``--quick``),
  on the plant ``--plant`` names (``exudyn``, the default, goal 2; ``mujoco``, goal 20; the
  fmpy comparison runs on that plant too).
- ``master_overhead_fraction``: share of that wall time outside the FMUs' doStep calls; it
  splits into ``fmu_exchange_fraction`` (inside the FMUs' get/set calls; per component
  ``exchange_<component>_fraction``) and ``master_own_fraction`` (the master's own Python).
- ``get_<c>_outputs_us``, ``set_<c>_inputs_us`` for the bus and the controller: the warm
  cost of one get of the outputs they feed and one set of the inputs they take (best of
  20000; 2000 with ``--quick``).
- ``vs_fmpy_ssp_ratio``: our wall time / fmpy.ssp.simulate_ssp's for the default system's
  `.ssd` with its three real FMUs, same step (2 ms: the bus's and controller's period, fmpy
  has one step for all) and scheme (Jacobi, every connector zero before the first step; the
  controller waits for its first valid measurement, docs/controller.md).
  ``vs_fmpy_ssp_ratio_stub_controller`` is the same with a stub controller (cosim.master.stubs; the
  figure before the controller could run under fmpy), ``vs_fmpy_ssp_ratio_stubs`` with every
  component a stub at 1 ms: the masters' own cost, nearly nothing else.
"""
from __future__ import annotations

import tempfile
import time as wallclock
from pathlib import Path

from cosim.master.contracts import CONTRACTS
from cosim.master.fmpy_ssp import simulate_like_fmpy, simulate_with_fmpy
from cosim.master.paths import DEFAULT_SYSTEM, PLANT_FMUS, SCENARIO_DIR
from cosim.master.runner import run_scenario
from cosim.master.slave import FmuSlave
from cosim.master.ssd import read_ssd
from cosim.master.stubs import build_stub_fmu

REALTIME_TARGET = {"exudyn": 2.0, "mujoco": 20.0}   # real-time factor goals per plant


def _against_fmpy(stop_s: float, step_s: float, sources) -> tuple[float, float]:
    """Wall times (ours, fmpy's) of the default system with `sources` swapped in."""
    reference, fmpy_wall_s = simulate_with_fmpy(DEFAULT_SYSTEM, stop_s, step_s, sources)
    names = [n for n in reference.dtype.names if n != "time"]
    started = wallclock.perf_counter()
    simulate_like_fmpy(DEFAULT_SYSTEM, stop_s, step_s, names, sources)
    return wallclock.perf_counter() - started, fmpy_wall_s


def _call_us(call, repeats: int, before=None) -> float:
    """Fastest time of `call` over `repeats`, µs (`before` runs untimed ahead of each)."""
    best_ns = None
    for _ in range(repeats):
        if before is not None:
            before()
        started = wallclock.perf_counter_ns()
        call()
        elapsed_ns = wallclock.perf_counter_ns() - started
        best_ns = elapsed_ns if best_ns is None else min(best_ns, elapsed_ns)
    return best_ns / 1000.0


def _exchange_calls_us(repeats: int) -> dict:
    """Warm cost of the master's get of a C FMU's connected outputs and set of its connected
    inputs (every type sent: a get of the inputs before each set makes it send again), µs."""
    system = read_ssd(DEFAULT_SYSTEM)
    figures = {}
    for name in ("bus", "controller"):
        slave = FmuSlave(name, system.components[name].source)
        slave.setup(0.0, None, {})
        slave.start()
        outputs = slave.group(sorted({c.source.split(".", 1)[1] for c in system.connections
                                      if c.source.startswith(name + ".")}))
        inputs = slave.group(sorted({c.target.split(".", 1)[1] for c in system.connections
                                     if c.target.startswith(name + ".")}))
        values = slave.get(inputs)
        figures[f"get_{name}_outputs_us"] = _call_us(lambda: slave.get(outputs), repeats)
        figures[f"set_{name}_inputs_us"] = _call_us(lambda: slave.set(inputs, values), repeats,
                                                    before=lambda: slave.get(inputs))
        slave.end()
    return figures


def measure(args) -> dict:
    stop_s = 2.0 if args.quick else 10.0
    plant = getattr(args, "plant", "exudyn")
    plant_swap = {"plant": PLANT_FMUS[plant]} if plant != "exudyn" else {}
    summary = run_scenario(SCENARIO_DIR / "track_circle.toml",
                           sets={"scenario.stop_time_s": str(stop_s)}, swaps=plant_swap)
    figures = {
        "simulated_s": stop_s,
        "realtime_factor": summary["realtime_factor"],
        "master_overhead_fraction": summary["master_overhead_fraction"],
        "fmu_exchange_fraction": summary["fmu_exchange_fraction"],
        "master_own_fraction": summary["master_overhead_fraction"]
        - summary["fmu_exchange_fraction"],
        "wall_time_s": summary["wall_time_s"],
    }
    for name, seconds in summary["step_wall_time_s"].items():
        figures[f"do_step_{name}_s"] = seconds
    for name, seconds in summary["exchange_wall_time_s"].items():
        figures[f"exchange_{name}_fraction"] = seconds / summary["wall_time_s"]
    figures.update(_exchange_calls_us(2000 if args.quick else 20000))
    figures["realtime_factor_target_met"] = summary["realtime_factor"] >= REALTIME_TARGET[plant]
    figures["master_overhead_target_met"] = summary["master_overhead_fraction"] <= 0.10

    with tempfile.TemporaryDirectory(prefix="rss6-bench-") as folder:
        stubs = {role: build_stub_fmu(role, Path(folder)) for role in CONTRACTS}
        for label, sources, step_s in (("", plant_swap, 0.002),
                                       ("_stub_controller", {**plant_swap,
                                                             "controller": stubs["controller"]},
                                        0.002),
                                       ("_stubs", stubs, 0.001)):
            ours_wall_s, fmpy_wall_s = _against_fmpy(stop_s, step_s, sources)
            figures[f"ours_wall_s{label}"] = ours_wall_s
            figures[f"fmpy_ssp_wall_s{label}"] = fmpy_wall_s
            figures[f"vs_fmpy_ssp_ratio{label}"] = ours_wall_s / fmpy_wall_s
    figures["not_slower_than_fmpy_ssp"] = figures["vs_fmpy_ssp_ratio"] <= 1.0
    return figures
