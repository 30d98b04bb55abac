"""DynamixelBus.fmu in sim mode: contract, register mapping, bus timing, faults."""
import math
import random

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from cosim.master.bus_fmu import BUS_FMU, BusDriver
from models.params import load_robot

ROBOT = load_robot()
PERIOD_S = ROBOT["bus.control_period_s"]
SIX = range(6)


def test_validates_and_runs_under_simulate_fmu():
    assert validate_fmu(str(BUS_FMU)) == []
    result = simulate_fmu(str(BUS_FMU), stop_time=0.02, step_size=PERIOD_S,
                          start_values={"dxl_present_position[1]": 2100})
    assert result["bus_ok"].all()
    assert result["error_count"][-1] == 0


def test_every_variable_has_unit_and_description():
    for variable in read_model_description(str(BUS_FMU)).modelVariables:
        assert variable.description, variable.name
        if variable.type == "Real":
            assert variable.unit, variable.name
        else:
            assert variable.description.endswith("]"), variable.name  # unit in brackets


def test_start_values_match_robot_toml():
    starts = {v.name: v.start for v in read_model_description(str(BUS_FMU)).modelVariables}
    for i in SIX:
        assert int(starts[f"servo_id[{i + 1}]"]) == ROBOT["servo.ids"][i]
        assert int(starts[f"zero_offset_ticks[{i + 1}]"]) == ROBOT["servo.zero_offset_ticks"][i]
        assert int(starts[f"direction[{i + 1}]"]) == ROBOT["servo.direction"][i]
    assert int(starts["baud_rate"]) == ROBOT["bus.baud_rate_bps"]
    assert starts["read_mode"] == ROBOT["bus.read_mode"]
    assert int(starts["failure_limit"]) == ROBOT["bus.failure_limit"]
    assert int(starts["fault_seed"]) == ROBOT["bus.fault_seed"]
    for name, key in [("return_delay", "bus.return_delay_s"), ("control_period", "bus.control_period_s"),
                      ("reply_timeout", "bus.reply_timeout_s"),
                      ("fault_loss_rate", "bus.fault_loss_rate"),
                      ("fault_corrupt_rate", "bus.fault_corrupt_rate"),
                      ("fault_timeout_rate", "bus.fault_timeout_rate"),
                      ("speed_unit", "servo.speed_unit_rpm"), ("load_unit", "servo.load_unit_fraction"),
                      ("current_unit", "servo.current_unit_A")]:
        assert float(starts[name]) == ROBOT[key], name


def _expected_joint_values(ticks, speed, load, current, servo):
    """docs/conventions.md "Servo registers", written out independently of the C code."""
    direction = ROBOT["servo.direction"][servo]
    zero = ROBOT["servo.zero_offset_ticks"][servo]
    sign = lambda reg: -1 if reg & 0x400 else 1
    return (direction * (ticks - zero) * 2 * math.pi / 4096,
            direction * sign(speed) * (speed & 0x3FF) * ROBOT["servo.speed_unit_rpm"] * 2 * math.pi / 60,
            direction * sign(load) * (load & 0x3FF) * ROBOT["servo.load_unit_fraction"],
            direction * ROBOT["servo.current_unit_A"] * (current - 2048))


def test_register_mapping_both_ways():
    rng = random.Random(11)
    with BusDriver() as bus:
        registers = [(rng.randrange(4096), rng.randrange(2048), rng.randrange(2048),
                      rng.randrange(4096)) for _ in SIX]
        goals = [rng.uniform(-1.5, 1.5) for _ in SIX]
        for i, (ticks, speed, load, current) in enumerate(registers):
            bus.set(f"dxl_present_position[{i + 1}]", ticks)
            bus.set(f"dxl_present_speed[{i + 1}]", speed)
            bus.set(f"dxl_present_load[{i + 1}]", load)
            bus.set(f"dxl_current[{i + 1}]", current)
        bus.set_array("goal_position", goals)
        bus.step(PERIOD_S)
        for i in SIX:
            expected = _expected_joint_values(*registers[i], servo=i)
            measured = (bus.get(f"position[{i + 1}]"), bus.get(f"velocity[{i + 1}]"),
                        bus.get(f"load[{i + 1}]"), bus.get(f"current[{i + 1}]"))
            np.testing.assert_allclose(measured, expected, rtol=1e-12, atol=1e-12)
            ticks = ROBOT["servo.zero_offset_ticks"][i] + ROBOT["servo.direction"][i] * goals[i] * 4096 / (2 * math.pi)
            assert bus.get(f"dxl_goal_position[{i + 1}]") == round(ticks)
        assert bus.get_array("servo_error") == [0] * 6
        # The round trip goal -> ticks -> position is exact to one tick.
        for i in SIX:
            bus.set(f"dxl_present_position[{i + 1}]", bus.get(f"dxl_goal_position[{i + 1}]"))
        bus.step(PERIOD_S)
        np.testing.assert_allclose(bus.get_array("position"), goals, atol=math.pi / 4096)


def test_servo_holds_present_position_at_start():
    with BusDriver(inputs={f"dxl_present_position[{i + 1}]": 1000 + 100 * i for i in SIX}) as bus:
        assert bus.get_array("dxl_goal_position") == [1000 + 100 * i for i in SIX]
        assert bus.get("bus_ok")


def _cycle_bytes(read_mode, n=6):
    """Bytes on the wire per cycle, from the packet formats (reference/dynamixel-mx64.md)."""
    sync_write = 6 + 2 + n * 3                  # FF FF FE LEN 83 CHK, addr, len, (id, lo, hi) each
    groups = (6, 2)                             # present position..load (36..41), current (68..69)
    if read_mode == "bulk":
        reads = sum(6 + 1 + 3 * n + n * (6 + length) for length in groups)
    else:
        reads = sum(n * (8 + 6 + length) for length in groups)
    n_status = n * len(groups)
    return sync_write + reads, n_status


@pytest.mark.parametrize("read_mode,baud,delay_s", [("bulk", 3_000_000, 0.0),
                                                     ("bulk", 1_000_000, 20e-6),
                                                     ("read", 2_000_000, 4e-6),
                                                     ("read", 57_600, 0.0)])
def test_cycle_time_is_bytes_at_baud_plus_return_delays(read_mode, baud, delay_s):
    with BusDriver({"read_mode": read_mode, "baud_rate": baud, "return_delay": delay_s,
                    "control_period": 0.1}) as bus:
        bus.step(0.1)
        n_bytes, n_status = _cycle_bytes(read_mode)
        expected = n_bytes * 10 / baud + n_status * delay_s
        assert bus.get("cycle_time") == pytest.approx(expected, rel=1e-12)
        assert not bus.get("overrun")


def test_default_cycle_fits_the_control_period():
    n_bytes, _ = _cycle_bytes(ROBOT["bus.read_mode"])
    with BusDriver() as bus:
        bus.step(PERIOD_S)
        assert bus.get("cycle_time") == pytest.approx(n_bytes * 10 / ROBOT["bus.baud_rate_bps"])
        assert bus.get("cycle_time") < PERIOD_S
        assert not bus.get("overrun")


def test_values_are_delivered_after_the_bus_time():
    # Cycle at 1 Mbps bulk: 196 bytes = 1.96 ms of a 4 ms period; the SYNC_WRITE (26 bytes)
    # arrives after 0.26 ms. Step at 0.5 ms: goals appear at the end of the first substep,
    # readings at the end of the fourth (2.0 ms >= 1.96 ms), not before.
    with BusDriver({"baud_rate": 1_000_000, "control_period": 0.004}) as bus:
        start_ticks = bus.get("dxl_goal_position[1]")
        bus.set("dxl_present_position[1]", 3000)
        bus.set("goal_position[1]", 0.3)
        seen_position, seen_goal = [], []
        for _ in range(8):
            bus.step(0.0005)
            seen_position.append(bus.get("position[1]"))
            seen_goal.append(bus.get("dxl_goal_position[1]"))
        moved = [abs(p - (3000 - 2048) * 2 * math.pi / 4096) < 1e-12 for p in seen_position]
        assert moved == [False, False, False, True, True, True, True, True]
        assert seen_goal[0] != start_ticks
        assert bus.get("cycle_time") == pytest.approx(1.96e-3)


def test_with_step_equal_to_period_readings_appear_at_next_step():
    with BusDriver() as bus:
        outputs = []
        for k in range(4):
            bus.set("dxl_present_position[2]", 2048 + 10 * (k + 1))
            outputs.append(bus.get("position[2]"))
            bus.step(PERIOD_S)
        outputs.append(bus.get("position[2]"))
        # direction[2] = -1; the reading taken in step k is visible right after it.
        expected = [0.0] + [-10 * (k + 1) * 2 * math.pi / 4096 for k in range(4)]
        np.testing.assert_allclose(outputs, expected, atol=1e-12)


def test_overrun_is_reported_when_a_cycle_does_not_fit():
    # At 57600 bit/s a bulk cycle (196 bytes) takes 34 ms: every 2 ms tick overruns and the
    # bus can only start a cycle every 18th tick (ceil(34.03 / 2) = 18).
    with BusDriver({"baud_rate": 57_600}) as bus:
        starts = []
        for _ in range(40):
            bus.step(PERIOD_S)
            starts.append(bus.get("overrun_count"))
        assert bus.get("overrun")
        cycle_s = _cycle_bytes("bulk")[0] * 10 / 57_600
        assert bus.get("cycle_time") == pytest.approx(cycle_s)
        ticks_per_cycle = math.ceil(cycle_s / PERIOD_S)
        assert ticks_per_cycle == 18
        # Cycles start at ticks 0, 18, 36; each is delivered (and counted) cycle_s later.
        delivered = [j for j in range(3) if j * ticks_per_cycle * PERIOD_S + cycle_s <= 40 * PERIOD_S]
        assert starts[-1] == len(delivered) == 2
        assert starts.index(1) == math.ceil(cycle_s / PERIOD_S) - 1


def _run_with_faults(parameters, n_steps=400, seed_registers=5):
    """Registers change every step, so a held value is recognisable. Returns per step the
    delivered positions and currents, the register values read, and the counters; entry 0
    is the start-up read (no registers of its own)."""
    rng = random.Random(seed_registers)
    history = []
    with BusDriver(parameters) as bus:
        # The start-up read: what the host holds before the first cycle.
        history.append((None, None, bus.get_array("position"), bus.get_array("current"),
                        bus.get("error_count"), bus.get("injected_faults"), bus.get("bus_ok")))
        assert n_steps * 9 < 4000
        ticks, currents = [10] * 6, [10] * 6
        for k in range(n_steps):
            # Strictly increasing registers: no value repeats, so a held one is recognisable.
            ticks = [t + 1 + rng.randrange(9) for t in ticks]
            currents = [c + 1 + rng.randrange(9) for c in currents]
            bus.set_array("dxl_present_position", ticks)
            bus.set_array("dxl_current", currents)
            bus.step(PERIOD_S)
            history.append((ticks, currents, bus.get_array("position"), bus.get_array("current"),
                            bus.get("error_count"), bus.get("injected_faults"), bus.get("bus_ok")))
    return history


def test_faults_counted_match_injected_and_no_corrupted_value_delivered():
    parameters = {"fault_loss_rate": 0.05, "fault_corrupt_rate": 0.15, "fault_timeout_rate": 0.03,
                  "fault_seed": 42}
    history = _run_with_faults(parameters)
    _, _, previous_positions, previous_currents, previous_errors, injected, _ = history[0]
    assert previous_errors == injected
    held_total = 0
    for ticks, currents, positions, amps, errors, injected, _ in history[1:]:
        assert errors == injected
        held = 0
        for i in SIX:
            fresh_position, _, _, fresh_current = _expected_joint_values(ticks[i], 0, 0, currents[i], i)
            if positions[i] != pytest.approx(fresh_position, abs=1e-12):
                # Not from this cycle's registers: must be exactly the last good value.
                assert positions[i] == previous_positions[i]
                held += 1
            if amps[i] != pytest.approx(fresh_current, abs=1e-12):
                assert amps[i] == previous_currents[i]
                held += 1
        # Every failed reply shows as exactly one held value.
        assert held == errors - previous_errors
        held_total += held
        previous_positions, previous_currents, previous_errors = positions, amps, errors
    # Injected rate: about 1 - (1-0.05)(1-0.03)(1-0.15) = 21.7 % of 12 replies x 400 cycles.
    n_replies = 12 * len(history)
    rate = 1 - (1 - 0.05) * (1 - 0.03) * (1 - 0.15)
    expected = rate * n_replies
    assert abs(history[-1][5] - expected) < 4 * math.sqrt(n_replies * rate * (1 - rate))
    assert held_total > 0


def test_faults_are_reproducible_from_the_seed():
    parameters = {"fault_loss_rate": 0.1, "fault_corrupt_rate": 0.1, "fault_seed": 7}
    first = _run_with_faults(parameters, n_steps=100)
    again = _run_with_faults(parameters, n_steps=100)
    other = _run_with_faults({**parameters, "fault_seed": 8}, n_steps=100)
    assert [h[2:] for h in first] == [h[2:] for h in again]
    assert [h[4] for h in first] != [h[4] for h in other]


def test_bus_ok_drops_after_failure_limit_consecutive_failures():
    limit = 4
    with BusDriver({"fault_loss_rate": 1.0, "failure_limit": limit}) as bus:
        # The start-up read is failure 1; cycle k (0-based) is failure k + 2.
        ok = []
        for _ in range(6):
            bus.step(PERIOD_S)
            ok.append(bus.get("bus_ok"))
        assert ok == [True] * (limit - 2) + [False] * (6 - limit + 2)
        assert bus.get("error_count") == 12 * 7


def test_missing_replies_cost_the_reply_timeout():
    with BusDriver({"fault_loss_rate": 1.0, "reply_timeout": 1e-4, "control_period": 0.01}) as bus:
        bus.step(0.01)
        sync_write = (6 + 2 + 18) * 10 / 3e6
        bulk_reads = 2 * (6 + 1 + 18) * 10 / 3e6
        assert bus.get("cycle_time") == pytest.approx(sync_write + bulk_reads + 2 * 1e-4)


def test_bad_parameters_and_inputs_are_named():
    log = []
    with pytest.raises(FMICallException):
        BusDriver({"servo_id[3]": 1, "baud_rate": 100, "fault_loss_rate": 1.5}, log=log)
    messages = " ".join(message for _, message in log)
    for name in ("servo_id[1] = servo_id[3]", "baud_rate", "fault_loss_rate"):
        assert name in messages
    log = []
    with BusDriver(log=log) as bus:
        with pytest.raises(FMICallException):
            bus.set("goal_position[1]", float("nan"))
        with pytest.raises(FMICallException):
            bus.set("dxl_present_position[1]", 70000)
        with pytest.raises(FMICallException):
            bus.set("baud_rate", 1_000_000)     # a fixed parameter after initialization
        bus.step(PERIOD_S)
        assert bus.get("bus_ok")
    assert any("vr=" in message for _, message in log)


def test_bench_bus_reports_its_figures():
    import argparse

    from cosim.bench.bus import measure

    figures = measure(argparse.Namespace(quick=True, json=None))
    for key in ("codec_packets_per_s", "dostep_us", "dostep_read_mode_us", "trivial_dostep_us"):
        assert figures[key] > 0.0, key
    n_bytes, _ = _cycle_bytes(ROBOT["bus.read_mode"])
    assert figures["cycle_time_s"] == pytest.approx(n_bytes * 10 / ROBOT["bus.baud_rate_bps"])
    assert figures["cycle_fits_period"] is True
