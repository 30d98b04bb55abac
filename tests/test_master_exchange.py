"""The master's per-step exchange: input plans (runs of links copied as slices) and
FmuSlave's get/set on preallocated arrays, skipping a type whose values did not change;
what FmuSlave leaves loaded, and what is left at process exit."""
import os
import subprocess
import sys

import pytest

from cosim.master.execution import Execution
from cosim.master.slave import FmuSlave, MockSlave
from cosim.master.paths import FMU_BUILD_DIR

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


def _sent(group, before):
    """The types whose FMI call ran since `before` (per-type call counts)."""
    counts = {kind: call.calls for call, _, kind in group.fmi_calls}
    return [kind for kind in counts if counts[kind] > before.get(kind, 0)], counts


def test_set_sends_only_the_types_that_changed(bus):
    names = [f"goal_position[{k}]" for k in range(1, 7)] \
        + [f"dxl_present_position[{k}]" for k in range(1, 7)]
    group = bus.group(names)
    goals, ticks = [0.1 * k for k in range(6)], [2000 + k for k in range(6)]
    bus.set(group, goals + ticks)
    sent, counts = _sent(group, {})
    assert sent == ["Real", "Integer"]
    bus.set(group, goals + [t + 1 for t in ticks])
    sent, counts = _sent(group, counts)
    assert sent == ["Integer"]
    bus.set(group, goals + [t + 1 for t in ticks])
    sent, counts = _sent(group, counts)
    assert sent == []
    assert bus.get(group) == goals + [t + 1 for t in ticks]
    _, counts = _sent(group, counts)          # the get refilled the buffers: send again
    bus.set(group, goals + [t + 1 for t in ticks])
    sent, _ = _sent(group, counts)
    assert sent == ["Real", "Integer"]


def test_set_converts_each_type_as_documented(bus):
    names = ["goal_position[1]", "dxl_present_position[1]", "dxl_present_position[2]",
             "dxl_present_position[3]", "dxl_present_position[4]"]
    group = bus.group(names)
    bus.set(group, ["0.25", 2000.5, 2001.5, "2002", True])   # half to even, strings, bool
    assert bus.get(group) == [0.25, 2000, 2002, 2002, 1]
    with pytest.raises(ValueError, match="nan"):
        bus.set(group, [0.0, float("nan"), 0, 0, 0])
    with pytest.raises(ValueError, match="could not convert"):
        bus.set(group, ["fast", 0, 0, 0, 0])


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
    # destructor, then its library destructor); cosim.master.slave releases it first, at Python's
    # exit. Valgrind sees the exit itself: no access to freed memory from that destructor,
    # no invalid write or free anywhere (its only reports are glibc's own dlopen reads).
    script = tmp_path / "plant_once.py"
    script.write_text(
        "from cosim.master.slave import FmuSlave\n"
        "from cosim.master.paths import FMU_BUILD_DIR\n"
        "slave = FmuSlave('plant', FMU_BUILD_DIR / 'Rss6Plant.fmu')\n"
        "slave.setup(0.0, 1.0, {})\nslave.start()\nslave.do_step(0.0, 0.001)\nslave.end()\n")
    run = subprocess.run(["valgrind", "-q", "--num-callers=8", sys.executable, str(script)],
                         capture_output=True, text=True, timeout=600,
                         env={**os.environ, "PYTHONMALLOC": "malloc"})
    assert run.returncode == 0, run.stderr[-2000:]
    assert "finalizePythonInterpreter" not in run.stderr
    assert "Invalid write" not in run.stderr and "Invalid free" not in run.stderr


def test_set_takes_booleans_from_truth_and_words():
    slave = FmuSlave("controller", FMU_BUILD_DIR / "CascadeController.fmu")
    slave.setup(0.0, None, {})
    slave.start()
    group = slave.group(["bus_ok"])
    try:
        for value, expected in ((" True ", True), ("off", False), ("YES", True), (0, False),
                                (1.0, True), ("", False)):
            slave.set(group, [value])
            assert slave.get(group) == [expected], value
    finally:
        slave.end()


def test_a_type_call_refuses_bad_construction_and_use():
    from cosim.master._fmi_calls import TypeCall

    with pytest.raises(RuntimeError, match="not initialised"):
        TypeCall.__new__(TypeCall).read([])
    with pytest.raises(ValueError, match="kind"):
        TypeCall(1, 1, 0, [1], 3)
    with pytest.raises(ValueError, match="NULL"):
        TypeCall(0, 0, 0, [1], 0)
