"""`rss6 bench sweep`: the sweep engine's speed-up from one to two local Dask workers.

A fixed 16-run study (4 stiffnesses by 4 delays of the one-axis impedance probe,
:mod:`cosim.sweep.probe`, each run a fixed amount of CPU work) runs on a local cluster of one
worker, then of two. Cluster start-up and the workers' first imports are outside the timing;
the timed part is :func:`cosim.sweep.run_study` from submission to the last row written, and
of three repeats on the same cluster the fastest counts (one with ``--quick``).

Figures: ``speedup_2_workers`` = wall time with one worker / wall time with two;
``overhead_fraction`` = (workers x wall time - summed run time) / summed run time with two
workers, i.e. the share of worker time not spent inside runs (scheduling, transfer, journal,
load imbalance); the same with one worker as ``overhead_fraction_1_worker``. The machine's
1-minute load average before and after is reported too: other processes on the cores take
their share from the workers, and the speed-up with them.
"""
from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from cosim.sweep import parse_study, run_study
from cosim.sweep.cluster import dask_client
from cosim.sweep.probe import impedance_step

RUNS = 16
STEPS_PER_RUN = {"full": 600_000, "quick": 150_000}
REPEATS = {"full": 3, "quick": 1}        # the fastest repeat counts (least disturbed)
STUDY = {
    "study": {"name": "bench_sweep", "scenario": "wrench_static",
              "runner": "cosim.sweep.probe:impedance_step"},
    "parameters": {"stiffness": {"set": "probe.stiffness", "values": [200.0, 400.0, 600.0, 800.0]},
                   "delay": {"set": "probe.delay_s", "values": [0.0, 0.005, 0.01, 0.02]}},
    "figures": {"overshoot_pct": "overshoot_pct", "stable": "stable"},
}


def timed_study(n_workers: int, steps: int, repeats: int, out_dir: Path) -> tuple[float, float]:
    """Run the bench study ``repeats`` times on one fresh local cluster; returns the fastest
    repeat's (wall time s, summed run time s)."""
    study = parse_study({**STUDY, "sets": {"probe.steps": steps}})
    timings = []
    with dask_client(None, n_workers) as client:
        client.run(impedance_step, None, {"probe.steps": "1"}, {})   # imports done beforehand
        for repeat in range(repeats):
            result = run_study(study, out_dir / f"repeat{repeat}", client)
            if len(result.records) != RUNS or result.failed:
                raise RuntimeError(f"bench study incomplete: {len(result.records)} of {RUNS} "
                                   f"runs, failed: {result.failed}")
            timings.append((result.wall_s, sum(record["task_s"] for record in result.records)))
    return min(timings)


def measure(args: argparse.Namespace) -> dict:
    steps = STEPS_PER_RUN["quick" if args.quick else "full"]
    repeats = REPEATS["quick" if args.quick else "full"]
    figures: dict[str, float | int] = {"runs": RUNS, "repeats": repeats,
                                       "cpu_count": os.cpu_count(),
                                       "load_average_before": os.getloadavg()[0]}
    with tempfile.TemporaryDirectory(prefix="rss6-bench-sweep-") as scratch:
        for n_workers in (1, 2):
            wall_s, task_s = timed_study(n_workers, steps, repeats, Path(scratch) / f"w{n_workers}")
            label = f"{n_workers}_worker{'s' if n_workers > 1 else ''}"
            figures[f"wall_s_{label}"] = wall_s
            figures[f"run_s_mean_{label}"] = task_s / RUNS
            figures[f"overhead_fraction_{label}"] = (n_workers * wall_s - task_s) / task_s
    figures["load_average_after"] = os.getloadavg()[0]
    figures["speedup_2_workers"] = figures["wall_s_1_worker"] / figures["wall_s_2_workers"]
    figures["overhead_fraction"] = figures["overhead_fraction_2_workers"]
    return figures
