"""`rss6 run SCENARIO --hardware PATH`: the scenario through real bytes on a pty to a lock-step
virtual robot gives the simulated-bus run's figures; a virtual robot that dies fails the run."""
import os
import signal

import numpy as np
import pytest

from cosim.master import hardware
from cosim.master.paths import resolve_scenario
from cosim.master.runner import run_scenario

# (scenario, stop time: None = its own length): each at its full length (about 25 s of the
# suite for track_circle's 10 s, both paths).
CASES = [("track_circle", None), ("collision", None), ("comply_platform", None)]
FIGURES = {"track_circle": ["rms_error_pct", "max_error_mm"],
           "collision": ["detect_ms", "stop_ms"],
           "comply_platform": ["direction_error_deg", "return_error_mm"]}


def _sets(stop_s):
    return {} if stop_s is None else {"scenario.stop_time_s": str(stop_s)}


@pytest.mark.parametrize("name, stop_s", CASES)
def test_through_the_wire_in_lock_step_as_through_the_simulated_bus(name, stop_s, tmp_path):
    link = str(tmp_path / "robot")
    simulated = run_scenario(resolve_scenario(name), tmp_path / "sim", _sets(stop_s))
    wire = run_scenario(resolve_scenario(name), tmp_path / "wire", _sets(stop_s), hardware=link)
    assert wire["passed"], wire["failed_checks"]
    assert simulated["passed"], simulated["failed_checks"]
    for figure in FIGURES[name]:
        assert wire[figure] == pytest.approx(simulated[figure], rel=0.10), figure
    if name == "track_circle":
        assert abs(wire["rms_error_pct"] - simulated["rms_error_pct"]) <= 0.05
    assert wire["hardware"]["loads_applied"] is True
    assert wire["hardware"]["servo_end"].startswith("virtual robot (lock-step)")
    assert wire["hardware"]["virtual_robot"]["host_cycles"] == round(wire["stop_time_s"] / 0.002)
    assert not os.path.lexists(link)                       # the virtual robot removed its link
    # The plant signals came back from the other side of the pty, sample for sample.
    sim_results = np.load(tmp_path / "sim" / "results.npy")
    wire_results = np.load(tmp_path / "wire" / "results.npy")
    assert sim_results.dtype.names == wire_results.dtype.names
    for column in ("plant.pose[1]", "plant.pose[3]", "controller.mode"):
        np.testing.assert_allclose(wire_results[column], sim_results[column], atol=1e-9)


def test_a_virtual_robot_killed_mid_run_fails_the_run(tmp_path, monkeypatch):
    started = []
    original = hardware.start_virtual_robot

    def remember(*args, **kwargs):
        end = original(*args, **kwargs)
        started.append(end)
        return end

    def kill_at_one_second(tick, stop_tick):
        if tick >= stop_tick // 2 and started and started[0].process.poll() is None:
            started[0].process.send_signal(signal.SIGKILL)
            started[0].process.wait()

    monkeypatch.setattr(hardware, "start_virtual_robot", remember)
    summary = run_scenario(resolve_scenario("collision"), tmp_path / "wire",
                           {"scenario.stop_time_s": "2.0"}, hardware=str(tmp_path / "robot"),
                           progress=kill_at_one_second)
    assert summary["passed"] is False
    assert {"bus_ok", "bus_errors", "virtual_robot"} <= set(summary["failed_checks"])
    bus_ok = next(c for c in summary["checks"] if c["name"] == "bus_ok")
    assert "bus_ok false from t = 1." in bus_ok["detail"]
    assert summary["hardware"]["virtual_robot"]["alive_until_the_end"] is False
    assert "died during the run" in summary["hardware"]["virtual_robot"]["exit"]


def test_real_servos_on_the_path_get_no_loads_and_the_summary_says_so(tmp_path):
    """A device already at PATH (here a servo emulator: no plant) is driven as real servos."""
    from rss6.servo_emulator import ServoEmulator
    from rss6.servo_port import ServoPort

    with ServoPort(ServoEmulator(time_constant_s=0.01), link=str(tmp_path / "dxl")) as port:
        summary = run_scenario(resolve_scenario("track_circle"), tmp_path / "out",
                               {"scenario.stop_time_s": "1.6"}, hardware=port.link)
    assert summary["hardware"]["loads_applied"] is False
    assert summary["hardware"]["servo_end"].startswith("a device already there")
    assert summary["hardware"]["plant_signals"].startswith("not recorded")
    assert summary["passed"] is False                     # no plant truth: no figures
    finite = next(c for c in summary["checks"] if c["name"] == "finite_signals")
    assert not finite["passed"] and finite["detail"].startswith("plant.pose[1] from t = 0 s")


def test_any_plant_of_the_role_behind_the_wire(tmp_path):
    """--swap plant=... reaches the virtual robot (--plant): the MuJoCo plant, same figures."""
    from cosim.master.paths import FMU_BUILD_DIR

    swaps = {"plant": FMU_BUILD_DIR / "Rss6PlantMuJoCo.fmu"}
    sets = {"scenario.stop_time_s": "2.0"}
    simulated = run_scenario(resolve_scenario("track_circle"), tmp_path / "sim", sets, swaps)
    wire = run_scenario(resolve_scenario("track_circle"), tmp_path / "wire", sets, swaps,
                        hardware=str(tmp_path / "robot"))
    assert wire["passed"], wire["failed_checks"]
    assert wire["rms_error_pct"] == pytest.approx(simulated["rms_error_pct"], abs=1e-12)
