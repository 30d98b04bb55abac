"""The benches' bookkeeping (their figures' keys and how they add up), not their speed."""
import argparse

import pytest


def quick():
    return argparse.Namespace(quick=True, json=None)


def test_bench_cosim_splits_the_wall_time_it_reports():
    from cosim.bench.master import measure

    figures = measure(quick())
    for key in ("realtime_factor", "master_overhead_fraction", "vs_fmpy_ssp_ratio"):
        assert figures[key] > 0.0, key
    assert figures["master_overhead_fraction"] == pytest.approx(
        figures["fmu_exchange_fraction"] + figures["master_own_fraction"])
    per_component = [figures[f"exchange_{name}_fraction"] for name in ("controller", "bus", "plant")]
    assert sum(per_component) == pytest.approx(figures["fmu_exchange_fraction"])
    in_steps = sum(figures[f"do_step_{name}_s"] for name in ("controller", "bus", "plant"))
    assert 1.0 - in_steps / figures["wall_time_s"] == pytest.approx(
        figures["master_overhead_fraction"])
    assert figures["realtime_factor"] == pytest.approx(
        figures["simulated_s"] / figures["wall_time_s"])
    for name in ("bus", "controller"):
        assert figures[f"get_{name}_outputs_us"] > 0.0 and figures[f"set_{name}_inputs_us"] > 0.0


def test_bench_controller_times_both_fmus_while_tracking():
    from cosim.bench.controller import measure

    figures = measure(quick())
    assert figures["dostep_us"] > 0.0 and figures["trivial_dostep_us"] > 0.0
    assert figures["ratio"] == pytest.approx(figures["dostep_us"] / figures["trivial_dostep_us"])
    assert figures["ratio_without_feedforward"] == pytest.approx(
        figures["dostep_without_feedforward_us"] / figures["trivial_dostep_us"])
    assert figures["modes_seen"] == [0]          # the perfect-servo drive never stops it
    assert figures["steps"] == 2000
    # callgrind counted the controller's periods only: thousands of instructions each
    assert figures["instruction_count_steps"] == 200
    assert 1e3 < figures["instructions_per_period"] < 1e6


def test_bench_bus_times_a_serial_cycle_and_the_virtual_robot():
    from cosim.bench.bus import serial_cycle_us, virtual_robot_realtime_factor

    assert 0.0 < serial_cycle_us(20) < 0.5e6           # below the bus's serial timeout
    assert virtual_robot_realtime_factor(10) > 0.0
