"""Property: any mutation of a committed scenario file, and any --set, either runs or stops
before step 0 with one named line (exit 2); never a traceback (issue 14).

A mutation replaces one value anywhere in the file (numbers of every sign and size, NaN,
infinities, strings, booleans, lists, tables), deletes a key or adds an unknown one. Runs
are kept short (the stop time is set to a few milliseconds unless the stop time is what is
mutated) and the example counts bounded, so the suite stays quick.
"""
import json
import math
import tempfile
from pathlib import Path

import tomllib
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.master.paths import SCENARIO_DIR
from rss6.cli import main

SCENARIOS = sorted(SCENARIO_DIR.glob("*.toml"))
SHORT_S = "0.004"

ODD_NUMBERS = [0, -1, 1, 2, 1e-10, 1e-3, 0.5, 1e9, -0.002, 4095, 100000,
               float("nan"), float("inf"), -float("inf")]
values = st.one_of(
    st.sampled_from(ODD_NUMBERS),
    st.integers(-10, 10),
    st.floats(allow_nan=True, allow_infinity=True, width=32),
    st.booleans(),
    st.sampled_from(["", "abc", "tracking", "TRACKING", "circle", "plant.pose[1]", "x.y",
                     "gauss-seidel", "jacobi", "system.ssd", "constant", "pulse"]),
    st.lists(st.sampled_from([0.0, 1.0, -1.0, "a", float("nan")]), max_size=3),
    st.just({"a": 1}),
)


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") \
            if math.isinf(value) else repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(value)


def toml_text(data: dict) -> str:
    """A TOML document of `data`, every table inline (enough for scenario files)."""
    return "".join(f"{json.dumps(key)} = {toml_value(value)}\n" for key, value in data.items())


def leaves(node, path=()):
    """Every (path, value) below `node`, tables and lists included."""
    yield path, node
    children = node.items() if isinstance(node, dict) else enumerate(node) \
        if isinstance(node, list) else ()
    for key, child in children:
        yield from leaves(child, path + (key,))


def replaced(data, path, value):
    if not path:
        return value
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return data


@st.composite
def mutated_scenarios(draw):
    path = draw(st.sampled_from(SCENARIOS))
    data = tomllib.loads(path.read_text())
    data["system"] = str(SCENARIO_DIR / data["system"])
    places = [p for p, _ in leaves(data) if p]
    place = draw(st.sampled_from(places))
    action = draw(st.sampled_from(["replace", "replace", "replace", "delete", "add"]))
    if action == "replace":
        data = replaced(data, place, draw(values))
    elif action == "delete":
        parent = data
        for key in place[:-1]:
            parent = parent[key]
        del parent[place[-1]]
    else:
        target = data
        for key in place[:-1]:
            target = target[key]
        if isinstance(target, dict):
            target["unknown_key"] = draw(values)
    return path.stem, place, data


SET_NAMES = ["scenario.stop_time_s", "scenario.realtime", "scenario.algorithm",
             "scenario.record.interval_s", "scenario.figures.settle_s", "scenario.figures.kind",
             "scenario.components.plant.step_s", "scenario.components.bus.step_s",
             "scenario.expect.max_bus_errors", "scenario.expect.modes",
             "controller.servo.p_gain_register", "controller.servo.i_gain_register",
             "controller.controller.trajectory.kind", "controller.inertia.platform.mass",
             "controller.controller.impedance.stiffness[1]", "bus.baud_rate", "bus.read_mode",
             "bus.fault_loss_rate", "bus.return_delay", "bus.control_period",
             "plant.obstacle_kind", "plant.obstacle_radius", "plant.substeps",
             "plant.robot_overrides", "plant.nothing", "nothing", "scenario"]
SET_VALUES = ["0", "1", "-1", "nan", "inf", "abc", "true", "maybe", "0.002", "0.0005", "1e-10",
              "100000", "12345", "3000000", "read", "bulk", "circle", "[\"TRACKING\"]", "",
              "0.5", "inertia.platform.mass=0.5", "{\"a\": 1}"]


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def check_outcome(status, stderr, out: Path):
    """Ran (0), or stopped before step 0 with one named line and nothing written (2), or
    failed mid-run keeping its results (1); never a traceback or an internal error."""
    assert "Traceback" not in stderr and "internal error" not in stderr, stderr
    assert status in (0, 1, 2), (status, stderr)
    if status == 0:
        assert (out / "summary.json").is_file()
    elif status == 2:
        lines = stderr.strip().splitlines()
        assert lines and lines[0].startswith("rss6 run: "), stderr
        assert len(lines) == 1 or "refused before the first step" in lines[0], stderr
        assert not out.exists(), "nothing is written before step 0"
    else:
        assert " failed at step " in stderr and (out / "results.csv").is_file(), stderr


def run(argv, capsys):
    try:
        status = main(argv)
    except SystemExit as exit:
        status = exit.code
    return status, capsys.readouterr().err


@settings(max_examples=20, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(mutation=mutated_scenarios())
def test_a_mutated_scenario_runs_or_stops_with_a_named_error(mutation, capsys):
    name, place, data = mutation
    with tempfile.TemporaryDirectory(prefix="rss6-property-") as folder:
        scenario = Path(folder) / f"{name}.toml"
        scenario.write_text(toml_text(data))
        out = Path(folder) / "out"
        short = [] if place[0] == "stop_time_s" else ["--set", f"scenario.stop_time_s={SHORT_S}"]
        if place[0] == "stop_time_s" and isinstance(data.get("stop_time_s"), (int, float)) \
                and not isinstance(data["stop_time_s"], bool) and data["stop_time_s"] > 0.05:
            short = ["--set", f"scenario.stop_time_s={SHORT_S}"]   # a long valid one
        status, stderr = run(["run", str(scenario), "--no-progress", "--out", str(out), *short],
                             capsys)
        check_outcome(status, stderr, out)


@settings(max_examples=20, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(scenario=st.sampled_from([p.stem for p in SCENARIOS]),
       sets=st.lists(st.tuples(st.sampled_from(SET_NAMES), st.sampled_from(SET_VALUES)),
                     min_size=1, max_size=3))
def test_any_set_runs_or_stops_with_a_named_error(scenario, sets, capsys):
    with tempfile.TemporaryDirectory(prefix="rss6-property-") as folder:
        out = Path(folder) / "out"
        argv = ["run", scenario, "--no-progress", "--out", str(out),
                "--set", f"scenario.stop_time_s={SHORT_S}"]
        for name, value in sets:
            if name == "scenario.stop_time_s" and _number(value) > 0.01:
                value = SHORT_S                 # a long valid stop time: keep the run short
            argv += ["--set", f"{name}={value}"]
        status, stderr = run(argv, capsys)
        check_outcome(status, stderr, out)
