"""A study on a real Dask cluster (scheduler and two workers as separate processes on
127.0.0.1) gives the same table as in process, and survives a killed worker."""
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import dask
import pytest
from distributed import Client

from cosim.sweep import load_study, run_study
from cosim.sweep.cluster import dask_client
from cosim.sweep.engine import JOURNAL_NAME, read_journal

DASK = [sys.executable, "-m", "distributed.cli"]
STUDY = """
[study]
name = "probe_cluster"
scenario = "wrench_static"
runner = "cosim.sweep.probe:impedance_step"
samples = {samples}
seed = 3

[parameters.stiffness]
set = "probe.stiffness"
values = [300.0, 900.0]

[parameters.delay]
set = "probe.delay_s"
values = [0.0, 0.015]

[parameters.damping]
set = "probe.damping"
uniform = [4.0, 60.0]

[sets]
"probe.steps" = {steps}

[figures]
overshoot_pct = "overshoot_pct"
stable = "stable"
"""


def start(args, log):
    return subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, cwd=Path.cwd(),
                            start_new_session=True)


def stop(processes):
    """Workers first, then the scheduler (a worker that lost its scheduler lingers)."""
    for process in reversed(processes):
        if process.poll() is None:
            process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@pytest.fixture
def cluster(tmp_path):
    """Scheduler plus two single-thread workers (no nanny, so a killed worker stays dead)."""
    scheduler_file = tmp_path / "scheduler.json"
    log = (tmp_path / "dask.log").open("w")
    processes = [start(DASK[:-1] + ["distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                    "--port", "0", "--no-dashboard",
                                    "--scheduler-file", str(scheduler_file)], log)]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists():
            assert processes[0].poll() is None, (tmp_path / "dask.log").read_text()
            assert time.monotonic() < deadline, "scheduler did not start"
            time.sleep(0.1)
        workers = [start(DASK[:-1] + ["distributed.cli.dask_worker", "--scheduler-file",
                                      str(scheduler_file), "--nthreads", "1", "--no-nanny",
                                      "--host", "127.0.0.1", "--no-dashboard",
                                      "--name", f"w{i}",
                                      "--local-directory", str(tmp_path / f"w{i}")], log)
                   for i in range(2)]
        processes += workers
        with Client(scheduler_file=str(scheduler_file)) as client:
            client.wait_for_workers(2, timeout=60)
            yield client, workers
    finally:
        stop(processes)
        log.close()


def records_written(out):
    """Complete journal lines so far (the study is appending to it meanwhile)."""
    journal = out / JOURNAL_NAME
    return journal.read_text().count("\n") if journal.exists() else 0


def write_study(tmp_path, samples, steps):
    path = tmp_path / "study.toml"
    path.write_text(STUDY.format(samples=samples, steps=steps))
    return load_study(path)


def test_cluster_table_equals_in_process_table(cluster, tmp_path):
    client, _ = cluster
    study = write_study(tmp_path, samples=3, steps=20_000)
    here = run_study(study, tmp_path / "here")
    there = run_study(study, tmp_path / "there", client)
    assert there.executed == here.executed == 12
    assert not there.failed
    assert there.table.read_text() == here.table.read_text()
    workers = {r["worker"] for r in read_journal(tmp_path / "there" / JOURNAL_NAME).values()}
    assert workers <= set(client.scheduler_info()["workers"]) and len(workers) == 2


def test_killed_worker_loses_no_run(cluster, tmp_path):
    client, workers = cluster
    study = write_study(tmp_path, samples=6, steps=200_000)   # 24 runs of ~0.1-0.3 s
    out = tmp_path / "killed"
    finished = {}
    thread = threading.Thread(target=lambda: finished.update(
        result=run_study(study, out, client)))
    thread.start()
    try:
        deadline = time.monotonic() + 60
        while records_written(out) < 4:
            assert time.monotonic() < deadline and thread.is_alive(), "study made no progress"
            time.sleep(0.02)
        address = {info["name"]: address
                   for address, info in client.scheduler_info()["workers"].items()}
        in_flight = []
        while not in_flight:   # the victim is running a task right now
            in_flight = list(client.processing(workers=[address["w0"]])[address["w0"]])
        os.killpg(workers[0].pid, signal.SIGKILL)
        workers[0].wait()
        done_at_kill = records_written(out)
    finally:
        thread.join(timeout=120)
    assert not thread.is_alive()
    result = finished["result"]
    assert done_at_kill < 24
    assert [r["run_id"] for r in result.records] == list(range(24))
    assert not result.failed, result.failed
    assert {r["worker"] for r in result.records} == {address["w0"], address["w1"]}
    lost_ids = {int(key.split("-")[-2]) for key in in_flight}
    assert address["w1"] in {result.records[i]["worker"] for i in lost_ids}   # retried there
    expected = run_study(study, tmp_path / "here")
    assert result.table.read_text() == expected.table.read_text()


def test_rss6_sweep_runs_unchanged_on_a_remote_scheduler(cluster, tmp_path):
    client, _ = cluster
    study = write_study(tmp_path, samples=2, steps=20_000)
    done = subprocess.run([sys.executable, "-m", "rss6.cli", "sweep", str(study.source),
                           "--scheduler", client.scheduler.address, "--out", str(tmp_path / "cli")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "probe_cluster: 8/8 runs (0 failed)" in done.stderr
    here = run_study(study, tmp_path / "here")
    assert (tmp_path / "cli" / "results.csv").read_text() == here.table.read_text()
    assert len(client.scheduler_info()["workers"]) == 2   # the CLI left the cluster running


def test_run_that_kills_every_worker_is_a_failed_row(tmp_path):
    path = tmp_path / "crash.toml"
    path.write_text("""
[study]
name = "probe_crash"
scenario = "wrench_static"
runner = "cosim.sweep.probe:impedance_step"

[parameters.crash]
set = "probe.crash"
values = [0, 0, 3, 0]

[figures]
peak_m = "peak_m"
""")
    study = load_study(path)
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}), \
            dask_client(n_workers=2) as client:
        result = run_study(study, tmp_path / "out", client)
    assert [r["run_id"] for r in result.records] == [0, 1, 2, 3]
    crashed = result.records[2]
    assert crashed["status"] == "failed" and crashed["crash"] == 3
    assert "task lost" in crashed["error"] and "KilledWorker" in crashed["error"]
    # a run that shared a dying worker may be lost with it: then it says so, and a rerun retries it
    assert all(r["status"] == "ok" or "task lost" in r["error"] for r in result.records)
