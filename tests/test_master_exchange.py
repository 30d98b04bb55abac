"""The master's per-step exchange: input plans (runs of links copied as slices) and
FmuSlave's get/set on preallocated arrays, skipping a type whose values did not change;
what FmuSlave leaves loaded, and what is left at process exit."""
import os
import subprocess
import sys

import pytest

from cosim.execution import Execution
from cosim.slave import FmuSlave, MockSlave
from rss6.paths import FMU_BUILD_DIR

BUS_FMU = FMU_BUILD_DIR / "DynamixelBus.fmu"


def test_runs_of_links_scaled_links_and_signals_in_one_input_group():
    def outputs(tick):
        return {f"y{k}": 10.0 * k + tick for k in range(5)}

    source = MockSlave("a", outputs=outputs(0),
                       step=lambda t, dt, u: outputs(round(t / dt) + 1))
    inputs = {"u0": 0.0, "u1": 0.0, "u2": 0.0, "w": 0.0, "u4": 0.0, "s": 0.0, "u3": 0.0}
    ex = Execution(0.001)
    ex.add_slave(source)
    ex.add_slave(MockSlave("b", inputs=inputs))
    for k in range(3):                       # a run of three: one slice copy
        ex.connect(f"a.y{k}", f"b.u{k}")
    ex.connect("a.y1", "b.w", factor=2.0, offset=0.5)
    ex.connect("a.y4", "b.u4")
    ex.add_signal("b.s", [lambda t: 1000.0 * t])
    ex.connect("a.y3", "b.u3")               # out of order: copied on its own
    ex.record([f"b.{name}" for name in inputs])
    results = ex.run(stop_tick=3).results
    for tick in range(3):                    # b sees a's outputs after a's step at this tick
        y = outputs(tick + 1)
        assert [results[f"b.u{k}"][tick] for k in range(5)] == [y[f"y{k}"] for k in range(5)]
        assert results["b.w"][tick] == 2.0 * y["y1"] + 0.5
        assert results["b.s"][tick] == pytest.approx(1000.0 * tick * 0.001)


@pytest.fixture
def bus():
    slave = FmuSlave("bus", BUS_FMU)
    slave.setup(0.0, None, {})
    slave.start()
    yield slave
    slave.end()


def _count_calls(slave):
    calls = []
    for name, function in list(slave._native.items()):
        slave._native[name] = lambda *args, f=function, n=name: calls.append(n) or f(*args)
    return calls


def test_set_sends_only_the_types_that_changed(bus):
    names = [f"goal_position[{k}]" for k in range(1, 7)] \
        + [f"dxl_present_position[{k}]" for k in range(1, 7)]
    group = bus.group(names)
    calls = _count_calls(bus)
    goals, ticks = [0.1 * k for k in range(6)], [2000 + k for k in range(6)]
    bus.set(group, goals + ticks)
    assert calls == ["fmi2SetReal", "fmi2SetInteger"]
    calls.clear()
    bus.set(group, goals + [t + 1 for t in ticks])
    assert calls == ["fmi2SetInteger"]
    calls.clear()
    bus.set(group, goals + [t + 1 for t in ticks])
    assert calls == []
    assert bus.get(group) == goals + [t + 1 for t in ticks]
    calls.clear()                             # the get refilled the arrays: send again
    bus.set(group, goals + [t + 1 for t in ticks])
    assert calls == ["fmi2SetReal", "fmi2SetInteger"]


def test_set_rounds_non_integer_values_for_integers(bus):
    group = bus.group([f"dxl_present_position[{k}]" for k in range(1, 4)])
    bus.set(group, [2000.4, 2000.6, True])
    assert bus.get(group) == [2000, 2001, 1]


def test_end_unloads_a_c_fmus_library():
    # FmuSlave's calls use fmpy's handle of the library: nothing keeps it loaded after end
    # (a second dlopen did, for the rest of the process, one copy per run)
    def mapped(unzip_dir):
        with open("/proc/self/maps") as maps:   # a deleted file's lines end in "(deleted)"
            return any(f"{unzip_dir}/binaries/linux64/DynamixelBus.so" in line for line in maps)

    slave = FmuSlave("bus", BUS_FMU)
    slave.setup(0.0, None, {})
    slave.start()
    slave.do_step(0.0, 0.002)
    unzip_dir = slave._unzip_dir
    assert mapped(unzip_dir)
    slave.end()
    assert not mapped(unzip_dir)


def test_a_process_that_ran_the_plant_fmu_exits_without_touching_freed_memory(tmp_path):
    # pythonfmu 0.7.0 frees its interpreter state twice at process exit (a static
    # destructor, then its library destructor); cosim.slave releases it first, at Python's
    # exit. Valgrind sees the exit itself: no access to freed memory from that destructor,
    # no invalid write or free anywhere (its only reports are glibc's own dlopen reads).
    script = tmp_path / "plant_once.py"
    script.write_text(
        "from cosim.slave import FmuSlave\n"
        "from rss6.paths import FMU_BUILD_DIR\n"
        "slave = FmuSlave('plant', FMU_BUILD_DIR / 'Rss6Plant.fmu')\n"
        "slave.setup(0.0, 1.0, {})\nslave.start()\nslave.do_step(0.0, 0.001)\nslave.end()\n")
    run = subprocess.run(["valgrind", "-q", "--num-callers=8", sys.executable, str(script)],
                         capture_output=True, text=True, timeout=600,
                         env={**os.environ, "PYTHONMALLOC": "malloc"})
    assert run.returncode == 0, run.stderr[-2000:]
    assert "finalizePythonInterpreter" not in run.stderr
    assert "Invalid write" not in run.stderr and "Invalid free" not in run.stderr
