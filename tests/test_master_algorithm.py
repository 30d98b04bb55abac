"""Fixed-step algorithm and execution with mock slaves (no FMU)."""
import time

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cosim.master.errors import SimulationError
from cosim.master.execution import Execution, FixedStepAlgorithm
from cosim.master.slave import MockSlave


def clock_slave(name, calls=None):
    """Outputs the time at the end of its last step."""
    return MockSlave(name, outputs={"t_end": 0.0},
                     step=lambda t, dt, u: {"t_end": t + dt}, calls=calls)


def copy_slave(name, calls=None):
    """Outputs the input it had during its last step."""
    return MockSlave(name, inputs={"u": 0.0}, outputs={"y": 0.0},
                     step=lambda t, dt, u: {"y": u["u"]}, calls=calls)


def test_time_is_integer_ticks_without_drift():
    calls = []
    ex = Execution(1e-3)
    ex.add_slave(clock_slave("a", calls), step_multiple=1)
    ex.record(["a.t_end"], every_ticks=1)
    report = ex.run(stop_tick=10_000)
    # accumulated 0.001 steps drift; tick * h does not
    assert calls[-1][1] == 9999 * 1e-3
    assert report.results["time"][-1] == 10_000 * 1e-3
    assert report.ticks == 10_000
    assert len(report.results) == 10_001


def test_step_multiples_decimate_and_step_the_right_length():
    calls = []
    ex = Execution(1e-3)
    ex.add_slave(clock_slave("fast", calls), step_multiple=1)
    ex.add_slave(clock_slave("slow", calls), step_multiple=4)
    ex.run(stop_tick=8)
    slow = [(t, dt) for n, t, dt in calls if n == "slow"]
    fast = [(t, dt) for n, t, dt in calls if n == "fast"]
    assert len(fast) == 8 and len(slow) == 2
    assert_allclose([t for t, _ in slow], [0.0, 0.004])
    assert_allclose([dt for _, dt in slow], [0.004, 0.004])


def test_gauss_seidel_sees_this_ticks_output_jacobi_the_previous():
    def build():
        ex = Execution(0.5)
        ex.add_slave(clock_slave("a"))
        ex.add_slave(copy_slave("b"))
        ex.connect("a.t_end", "b.u")
        ex.record(["b.y"])
        return ex

    gauss = build().run(4, FixedStepAlgorithm("gauss-seidel")).results["b.y"]
    jacobi = build().run(4, FixedStepAlgorithm("jacobi")).results["b.y"]
    # rows at t = 0, 0.5, 1, 1.5, 2; b.y(t_n) is what b received during its step ending at t_n
    assert_allclose(gauss, [0.0, 0.5, 1.0, 1.5, 2.0])
    assert_allclose(jacobi, [0.0, 0.0, 0.5, 1.0, 1.5])


def test_causal_order_reverses_what_gauss_seidel_sees():
    ex = Execution(0.5)
    ex.add_slave(clock_slave("a"))
    ex.add_slave(copy_slave("b"))
    ex.connect("a.t_end", "b.u")
    ex.record(["b.y"])
    # b before a: like Jacobi for this chain
    result = ex.run(4, FixedStepAlgorithm("gauss-seidel", order=["b", "a"])).results["b.y"]
    assert_allclose(result, [0.0, 0.0, 0.5, 1.0, 1.5])


def test_connection_transformation_and_integer_target():
    ex = Execution(1.0)
    ex.add_slave(clock_slave("a"))
    ex.add_slave(MockSlave("b", inputs={"ticks": 0}))
    ex.connect("a.t_end", "b.ticks", factor=10.0, offset=2.0)
    ex.record(["b.ticks"])
    result = ex.run(3).results
    assert result["b.ticks"].dtype == np.int64
    assert_allclose(result["b.ticks"], [12.0, 22.0, 32.0, 32.0])


def test_signals_drive_inputs_and_are_recorded_as_applied():
    ex = Execution(0.25)
    ex.add_slave(copy_slave("b"))
    ex.add_signal("b.u", [lambda t: 2.0 * t, lambda t: 1.0])
    ex.record(["b.u", "b.y"])
    result = ex.run(4).results
    assert_allclose(result["b.u"][:4], 1.0 + 2.0 * np.array([0.0, 0.25, 0.5, 0.75]))
    # y(t_n) is the input applied from t_{n-1}
    assert_allclose(result["b.y"][1:], result["b.u"][:-1])


def test_recording_interval():
    ex = Execution(1e-3)
    ex.add_slave(clock_slave("a"))
    ex.record(["a.t_end"], every_ticks=10)
    result = ex.run(100).results
    assert_allclose(result["time"], np.arange(11) * 0.01)
    assert_allclose(result["a.t_end"], result["time"])


def test_failure_keeps_the_rows_recorded_so_far_and_names_step_and_time():
    def explode(t, dt, u):
        if t >= 0.005:
            raise RuntimeError("servo overheated")
        return {"t_end": t + dt}

    failing = MockSlave("plant", outputs={"t_end": 0.0}, step=explode)
    other = clock_slave("bus")
    ex = Execution(1e-3)
    ex.add_slave(other)
    ex.add_slave(failing)
    ex.record(["plant.t_end"])
    with pytest.raises(SimulationError) as caught:
        ex.run(100)
    error = caught.value
    assert error.component == "plant" and error.step == 5
    assert error.time_s == pytest.approx(0.005)
    assert "servo overheated" in str(error)
    assert_allclose(error.results["plant.t_end"], [0.0, 0.001, 0.002, 0.003, 0.004])
    assert failing.ended and other.ended


def test_wiring_errors_name_the_variable():
    ex = Execution(1.0)
    ex.add_slave(clock_slave("a"))
    ex.add_slave(copy_slave("b"))
    ex.connect("a.t_end", "b.u")
    with pytest.raises(ValueError, match="b.u is driven twice"):
        ex.add_signal("b.u", [lambda t: 0.0])
    with pytest.raises(ValueError, match="causality input"):
        ex.connect("b.u", "b.u")
    with pytest.raises(KeyError, match="nope"):
        ex.connect("a.nope", "b.u")
    with pytest.raises(KeyError, match="no component 'c'"):
        ex.record(["c.y"])


def test_parameters_reach_the_slave():
    slave = clock_slave("a")
    ex = Execution(1.0)
    ex.add_slave(slave, parameters={"gain": 3.0})
    ex.run(1)
    assert slave.parameters == {"gain": 3.0}


def test_realtime_mode_paces_and_counts_overruns():
    ex = Execution(0.01)
    ex.add_slave(clock_slave("a"))
    started = time.perf_counter()
    report = ex.run(5, realtime=True)
    assert time.perf_counter() - started >= 0.05
    assert report.overruns == 0

    slow = MockSlave("slow", outputs={"y": 0.0},
                     step=lambda t, dt, u: time.sleep(0.03) or {"y": t})
    ex = Execution(0.01)
    ex.add_slave(slow)
    report = ex.run(3, realtime=True)
    assert report.overruns >= 2 and report.max_lateness_s > 0.02


def test_zero_initial_outputs_as_fmpy_ssp_does():
    def run(initial_outputs):
        ex = Execution(0.5)
        ex.add_slave(MockSlave("a", outputs={"y": 7.0}, step=lambda t, dt, u: {"y": 7.0}))
        ex.add_slave(copy_slave("b"))
        ex.connect("a.y", "b.u")
        ex.record(["b.y"])
        return ex.run(2, FixedStepAlgorithm("jacobi", initial_outputs=initial_outputs)).results

    assert_allclose(run("zero")["b.y"], [0.0, 0.0, 7.0])
    assert_allclose(run("initialised")["b.y"], [0.0, 7.0, 7.0])


def test_docstring_examples_run():
    import doctest

    import cosim.master.execution

    assert doctest.testmod(cosim.master.execution).failed == 0
