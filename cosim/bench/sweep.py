"""`rss6 bench sweep`: the sweep engine's speed-up from one to two local Dask workers.

A fixed 16-run study (4 stiffnesses by 4 delays of the one-axis impedance probe,
:mod:`cosim.sweep.probe`, each run a fixed amount of CPU work) runs on a local cluster of one
worker, then of two. Cluster start-up and the workers' first imports are outside the timing;
the timed part is :func:`cosim.sweep.run_study` from submission to the last row written. Both
clusters stay up and the repeats alternate between them, so both see the same machine load;
of three repeats per cluster the fastest counts (one with ``--quick``).

Figures: ``speedup_2_workers`` = wall time with one worker / wall time with two;
``overhead_fraction`` = scheduler overhead with two workers: the summed gaps on each worker
between the end of one run and the start of its next (result transfer, journal, scheduling),
over the summed run time; ``idle_fraction_*`` = (workers x wall time - summed run time) /
summed run time, all worker time outside runs (also the first dispatch and the idle tail
while the last run finishes); each also for one worker. ``plain_processes_speedup`` is the
control: two plain Python processes running the same probe work side by side against one
(no Dask; imports done, both released at one instant), i.e. what the machine's two cores give
to any pool. The machine's
1-minute load average before and after is reported too: other processes on the cores take
their share from the workers, and the speed-up with them.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from cosim.sweep import parse_study, run_study
from cosim.sweep.cluster import dask_client
from cosim.sweep.probe import impedance_step

RUNS = 16
STEPS_PER_RUN = {"full": 600_000, "quick": 150_000}
PLAIN_START_DELAY_S = 5.0   # plain processes import within this, then start together
REPEATS = {"full": 3, "quick": 1}        # per worker count; the fastest counts (least disturbed)
STUDY = {
    "study": {"name": "bench_sweep", "scenario": "wrench_static",
              "runner": "cosim.sweep.probe:impedance_step"},
    "parameters": {"stiffness": {"set": "probe.stiffness", "values": [200.0, 400.0, 600.0, 800.0]},
                   "delay": {"set": "probe.delay_s", "values": [0.0, 0.005, 0.01, 0.02]}},
    "figures": {"overshoot_pct": "overshoot_pct", "stable": "stable"},
}


def scheduling_gaps_s(records: list[dict]) -> float:
    """Summed time each worker spent between the end of one run and the start of its next."""
    gaps_s = 0.0
    for worker in {record["worker"] for record in records}:
        runs = sorted((r for r in records if r["worker"] == worker),
                      key=lambda r: r["start_unix_s"])
        gaps_s += sum(later["start_unix_s"] - (earlier["start_unix_s"] + earlier["task_s"])
                      for earlier, later in zip(runs, runs[1:]))
    return gaps_s


def timed_study(client, study, out_dir: Path) -> tuple[float, float, float]:
    """Run the bench study once on ``client``; returns (wall time s, summed run time s,
    summed scheduling gaps s)."""
    result = run_study(study, out_dir, client)
    if len(result.records) != RUNS or result.failed:
        raise RuntimeError(f"bench study incomplete: {len(result.records)} of {RUNS} runs, "
                           f"failed: {result.failed}")
    return (result.wall_s, sum(record["task_s"] for record in result.records),
            scheduling_gaps_s(result.records))


def plain_process_wall_s(n_processes: int, steps: int, runs_each: int) -> float:
    """Wall time of ``n_processes`` plain Python processes (no Dask) each running the probe
    ``runs_each`` times, all starting at one instant after their imports: what the machine's
    cores give to parallel work."""
    start_unix_s = time.time() + PLAIN_START_DELAY_S
    code = ("import time\nfrom cosim.sweep.probe import impedance_step\n"
            f"time.sleep(max(0.0, {start_unix_s!r} - time.time()))\n"
            f"for _ in range({runs_each}): impedance_step(None, {{'probe.steps': '{steps}'}}, {{}})\n"
            "print(time.time())")
    processes = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                                  text=True) for _ in range(n_processes)]
    outputs = [process.communicate()[0] for process in processes]
    if any(process.returncode for process in processes):
        raise RuntimeError("a plain probe process failed")
    return max(float(output) for output in outputs) - start_unix_s


def measure(args: argparse.Namespace) -> dict:
    steps = STEPS_PER_RUN["quick" if args.quick else "full"]
    repeats = REPEATS["quick" if args.quick else "full"]
    figures: dict[str, float | int] = {"runs": RUNS, "repeats": repeats,
                                       "cpu_count": os.cpu_count(),
                                       "load_average_before": os.getloadavg()[0]}
    study = parse_study({**STUDY, "sets": {"probe.steps": steps}})
    timings: dict[int, list[tuple[float, float, float]]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory(prefix="rss6-bench-sweep-") as scratch, \
            dask_client(None, 1) as one, dask_client(None, 2) as two:
        for client in (one, two):   # imports done before any timing
            client.run(impedance_step, None, {"probe.steps": "1"}, {})
        for repeat in range(repeats):   # alternate, so both see the same machine load
            for n_workers, client in ((1, one), (2, two)):
                timings[n_workers].append(
                    timed_study(client, study, Path(scratch) / f"w{n_workers}-{repeat}"))
    for n_workers, measured in timings.items():
        wall_s, task_s, gaps_s = min(measured)
        label = f"{n_workers}_worker{'s' if n_workers > 1 else ''}"
        figures[f"wall_s_{label}"] = wall_s
        figures[f"run_s_mean_{label}"] = task_s / RUNS
        figures[f"overhead_fraction_{label}"] = gaps_s / task_s
        figures[f"idle_fraction_{label}"] = (n_workers * wall_s - task_s) / task_s
    runs_each = RUNS // 2
    plain_s = {1: [], 2: []}
    for _ in range(repeats):   # alternate, the fastest of each counts, as above
        for n_processes in (1, 2):
            plain_s[n_processes].append(plain_process_wall_s(n_processes, steps, runs_each))
    figures["plain_processes_speedup"] = 2 * min(plain_s[1]) / min(plain_s[2])
    figures["load_average_after"] = os.getloadavg()[0]
    figures["speedup_2_workers"] = figures["wall_s_1_worker"] / figures["wall_s_2_workers"]
    figures["overhead_fraction"] = figures["overhead_fraction_2_workers"]
    return figures
