"""An honest verdict: `passed` is the conjunction of named checks, the run's health among them.

The checks are read from synthetic results whose answer is known, then from three unhealthy
runs of the real system: a dead bus, a serial bus whose servos vanish mid-run and a serial
run against the physics-less servo emulator (a false collision). Each must fail, naming the
check.
"""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cosim import run_scenario
from cosim.master.contracts import MODE_NAMES
from cosim.master.paths import SCENARIO_DIR
from cosim.master.scenario import Expectations, load_scenario
from cosim.master.verdict import describe_failed, health_checks, mode_sequence, verdict

TRACK_CIRCLE = SCENARIO_DIR / "track_circle.toml"


def results_with(n=100, interval_s=0.01, **columns):
    names = ["time", "controller.mode", "bus.bus_ok", "bus.error_count", "plant.pose[1]"]
    kinds = {"controller.mode": np.int64, "bus.bus_ok": np.bool_, "bus.error_count": np.int64}
    results = np.zeros(n, dtype=[(name, kinds.get(name, np.float64)) for name in names])
    results["time"] = np.arange(n) * interval_s
    results["bus.bus_ok"] = True
    for name, values in columns.items():
        results[name.replace("__", ".").replace("_1_", "[1]")] = values
    return results


def by_name(checks):
    return {c["name"]: c for c in checks}


def modes(*names_and_counts):
    return np.concatenate([[MODE_NAMES.index(name)] * count for name, count in names_and_counts])


def test_a_healthy_record_passes_every_check():
    checks = health_checks(results_with(), Expectations(), shortened=False)
    assert sorted(by_name(checks)) == ["bus_errors", "bus_ok", "end_mode", "finite_signals",
                                       "mode_sequence", "no_fault"]
    assert verdict(checks) and describe_failed(checks) == []
    for c in checks:    # the schema of docs/scenarios.md
        assert set(c) >= {"name", "kind", "value", "limit", "unit", "passed"}
        assert c["kind"] == "health"
        json.dumps(c)


def test_bus_ok_may_drop_only_inside_the_declared_fault_windows():
    ok = np.ones(100, dtype=bool)
    ok[40:50] = False                       # 0.40 .. 0.49 s
    results = results_with(bus__bus_ok=ok)
    failed = by_name(health_checks(results, Expectations(), shortened=False))["bus_ok"]
    assert not failed["passed"] and failed["value"] == pytest.approx(0.1)
    assert "t = 0.4 s" in failed["detail"]
    declared = Expectations(bus_fault_windows_s=[(0.4, 0.5)])
    assert by_name(health_checks(results, declared, shortened=False))["bus_ok"]["passed"]
    too_short = Expectations(bus_fault_windows_s=[(0.4, 0.45)])
    late = by_name(health_checks(results, too_short, shortened=False))["bus_ok"]
    assert not late["passed"] and "t = 0.46 s" in late["detail"]


def test_bus_errors_within_what_the_scenario_declares():
    results = results_with(bus__error_count=np.repeat([0, 12, 24, 36], 25))
    assert not by_name(health_checks(results, Expectations(), False))["bus_errors"]["passed"]
    assert by_name(health_checks(results, Expectations(max_bus_errors=36), False)
                   )["bus_errors"]["passed"]


@pytest.mark.parametrize("sequence, expected, shortened, failed", [
    # track_circle never leaves TRACKING
    ([("TRACKING", 100)], ["TRACKING"], False, set()),
    ([("TRACKING", 10), ("COLLISION_STOP", 90)], ["TRACKING"], False, {"mode_sequence"}),
    # collision: COLLISION_STOP and back to TRACKING
    ([("TRACKING", 40), ("COLLISION_STOP", 20), ("RECOVERING", 20), ("TRACKING", 20)],
     ["TRACKING", "COLLISION_STOP", "RECOVERING", "TRACKING"], False, set()),
    ([("TRACKING", 40), ("COLLISION_STOP", 60)],
     ["TRACKING", "COLLISION_STOP", "RECOVERING", "TRACKING"], False, {"mode_sequence"}),
    # a shortened run: the start of the sequence
    ([("TRACKING", 40), ("COLLISION_STOP", 60)],
     ["TRACKING", "COLLISION_STOP", "RECOVERING", "TRACKING"], True, set()),
    # ending COMPLIANT fails unless the scenario says so, shortened or not
    ([("TRACKING", 40), ("COLLISION_STOP", 10), ("COMPLIANT", 50)],
     ["TRACKING", "COLLISION_STOP", "COMPLIANT", "RECOVERING", "TRACKING"], True, {"end_mode"}),
    # FAULT: never, and never an end
    ([("TRACKING", 40), ("FAULT", 60)], ["TRACKING"], False,
     {"mode_sequence", "end_mode", "no_fault"}),
    ([("TRACKING", 40), ("FAULT", 60)], ["TRACKING"], True,
     {"mode_sequence", "end_mode", "no_fault"}),
])
def test_the_mode_sequence_the_scenario_expects(sequence, expected, shortened, failed):
    results = results_with(controller__mode=modes(*sequence))
    checks = health_checks(results, Expectations(modes=expected), shortened)
    assert {c["name"] for c in checks if not c["passed"]} == failed
    assert by_name(checks)["mode_sequence"]["value"] == mode_sequence(results["controller.mode"])


def test_a_scenario_may_expect_a_fault_and_end_in_it():
    results = results_with(controller__mode=modes(("TRACKING", 40), ("FAULT", 60)))
    expect = Expectations(modes=["TRACKING", "FAULT"], end_modes=["FAULT"])
    assert verdict(health_checks(results, expect, shortened=False))


def test_a_nan_in_any_recorded_signal_fails_naming_it():
    pose = np.zeros(100)
    pose[70:] = np.nan
    checks = by_name(health_checks(results_with(plant__pose_1_=pose), Expectations(), False))
    assert not checks["finite_signals"]["passed"]
    assert "plant.pose[1] from t = 0.7 s" in checks["finite_signals"]["detail"]


def test_the_expectations_are_checked_in_the_scenario_file(tmp_path):
    text = TRACK_CIRCLE.read_text()
    for table, message in [('modes = ["TRACKNG"]', "expect.modes"),
                           ("bus_fault_windows_s = [[2.0, 1.0]]", "expect.bus_fault_windows_s"),
                           ("max_bus_errors = -1", "expect.max_bus_errors"),
                           ("bus_ok = true", "expect.bus_ok: unknown key")]:
        path = tmp_path / "s.toml"
        path.write_text(text.replace('system = "system.ssd"', f'system = "{SCENARIO_DIR}/system.ssd"')
                        + f"\n[expect]\n{table}\n")
        with pytest.raises(Exception, match=message.replace("[", r"\[")):
            load_scenario(path)


def failed_checks(summary):
    return {c["name"]: c for c in summary["checks"] if not c["passed"]}


def test_a_dead_bus_fails_the_verdict_naming_the_bus_checks(tmp_path):
    # every status packet lost: the controller has no feedback and stays in TRACKING, and
    # the plant still follows the goals the bus writes; only the bus checks see it
    summary = run_scenario(TRACK_CIRCLE, tmp_path, sets={
        "scenario.stop_time_s": "0.3", "bus.fault_loss_rate": "1.0"})
    assert summary["passed"] is False
    failed = failed_checks(summary)
    assert {"bus_ok", "bus_errors"} <= set(failed)
    assert failed["bus_errors"]["value"] > 100
    assert json.loads((tmp_path / "summary.json").read_text())["failed_checks"] == \
        summary["failed_checks"]


def test_the_console_prints_the_failed_checks(tmp_path):
    run = subprocess.run([sys.executable, "-m", "rss6.cli", "run", "track_circle", "--out",
                          str(tmp_path), "--no-progress", "--set", "scenario.stop_time_s=0.2",
                          "--set", "bus.fault_loss_rate=1.0"],
                         capture_output=True, text=True, timeout=120)
    assert "check failed: bus_ok = " in run.stdout and "check failed: bus_errors = " in run.stdout
    assert "Traceback" not in run.stderr


@pytest.fixture
def emulator(tmp_path):
    """`rss6 servo-emulator` in its own process (physics-less: first-order servos), its pty
    linked at tmp_path/dxl; killed at the end."""
    link = tmp_path / "dxl"
    process = subprocess.Popen([sys.executable, "-m", "rss6.cli", "servo-emulator", "--link",
                                str(link), "--duration", "120"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30.0
    while not link.exists() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    if not link.exists():
        process.kill()
        pytest.fail(f"servo emulator did not start: {process.communicate()}")
    yield process, link
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def serial(link):
    return {"bus.serial_mode": "true", "bus.serial_device": str(link),
            "bus.baud_rate": "1000000"}


def test_a_false_collision_against_the_physics_less_emulator_fails_the_mode_check(
        emulator, tmp_path):
    # the emulator's currents come from its position error, not from the robot's dynamics:
    # the force monitor sees a wrench that is not there and stops
    _, link = emulator
    summary = run_scenario(TRACK_CIRCLE, tmp_path,
                           sets={"scenario.stop_time_s": "0.3", **serial(link)})
    assert summary["passed"] is False
    failed = failed_checks(summary)
    assert "mode_sequence" in failed
    assert "COLLISION_STOP" in failed["mode_sequence"]["value"]


def test_servos_vanishing_mid_run_fail_the_bus_checks(emulator, tmp_path):
    process, link = emulator

    def kill_at_a_third(tick, stop_tick):
        if tick >= stop_tick // 3 and process.poll() is None:
            process.kill()
            process.wait()

    summary = run_scenario(TRACK_CIRCLE, tmp_path, progress=kill_at_a_third,
                           sets={"scenario.stop_time_s": "0.3", **serial(link)})
    assert summary["passed"] is False
    failed = failed_checks(summary)
    assert {"bus_ok", "bus_errors"} <= set(failed)
    assert failed["bus_ok"]["value"] > 0.1    # about the last two thirds of the run
