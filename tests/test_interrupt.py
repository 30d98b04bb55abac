"""SIGINT and SIGTERM during `rss6 run`: the run stops at its current step, saves what it
computed (results, plots, summary.json with ``interrupted_at_s`` and ``passed: false``) and
exits 130. Real signals to a real process, several times at random moments of the stepping,
since losing results was a race (2 of 25 tries before)."""
import json
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

TRIES = [signal.SIGINT, signal.SIGTERM, signal.SIGINT, signal.SIGTERM, signal.SIGINT]


def start_run(out, stop_time_s="3"):
    """`rss6 run track_circle` with its progress bar on stderr (the sign it is stepping)."""
    return subprocess.Popen([sys.executable, "-m", "rss6.cli", "run", "track_circle", "--out",
                             str(out), "--set", f"scenario.stop_time_s={stop_time_s}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def wait_until_stepping(process, timeout_s=120.0):
    """Read stderr until the progress bar starts; return what was read."""
    seen = b""
    deadline = time.monotonic() + timeout_s
    while b"[" not in seen and time.monotonic() < deadline:
        byte = process.stderr.read(1)
        if not byte:
            break
        seen += byte
    return seen


@pytest.mark.parametrize("try_number", range(len(TRIES)))
def test_a_signal_stops_the_run_and_keeps_what_it_computed(try_number, tmp_path):
    number = TRIES[try_number]
    out = tmp_path / "run"
    process = start_run(out)
    try:
        seen = wait_until_stepping(process)
        assert b"[" in seen, f"the run never started stepping: {seen!r}"
        time.sleep(random.Random(try_number).uniform(0.0, 0.8))
        process.send_signal(number)
        stdout, stderr = process.communicate(timeout=180)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    stderr = (seen + stderr).decode()
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["passed"] is False
    assert summary["interrupted_by"] == number.name
    assert 0.0 <= summary["interrupted_at_s"] <= 3.0
    assert "completed" in summary["failed_checks"]
    results = np.load(out / "results.npy")
    assert results["time"][-1] == pytest.approx(summary["interrupted_at_s"], abs=0.011)
    assert (out / "results.csv").is_file() and (out / "signals.png").is_file()
    assert f"interrupted ({number.name})" in stderr
