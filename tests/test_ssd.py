"""SSP system files: the default system, malformed files, and fmpy's own SSP run agreeing
with our master under the same coupling scheme."""
import shutil

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cosim.master.contracts import CONTRACTS
from cosim.master.errors import ScenarioError
from cosim.master.fmpy_ssp import simulate_like_fmpy, simulate_with_fmpy
from cosim.master.paths import DEFAULT_SYSTEM
from cosim.master.ssd import pack_ssp, read_ssd, validate_ssd
from cosim.master.stubs import build_stub_fmu


@pytest.fixture(scope="module")
def stubs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("stubs")
    return {role: build_stub_fmu(role, folder) for role in CONTRACTS}


def test_default_system_wires_the_contract():
    system = read_ssd(DEFAULT_SYSTEM)
    assert list(system.components) == ["controller", "bus", "plant"]
    assert {n: c.step_s for n, c in system.components.items()} == {
        "controller": 0.002, "bus": 0.002, "plant": 0.001}
    targets = {c.target for c in system.connections}
    # every input of the loop is driven; the plant's scenario inputs are left to signals
    for role, requirements in CONTRACTS.items():
        for need in requirements:
            if need.causality == "input" and not need.name.startswith("ext_"):
                assert f"{role}.{need.name}" in targets
    assert "plant.ext_force[1]" not in targets
    assert all(c.factor == 1.0 and c.offset == 0.0 for c in system.connections)


def test_problems_name_the_line(tmp_path):
    text = DEFAULT_SYSTEM.read_text()
    text = text.replace('endConnector="goal_position[1]"', 'endConnector="goal_position[9]"', 1)
    text = text.replace('<rss6:Step size_s="0.001"/>', '<rss6:Step size_s="fast"/>')
    broken = tmp_path / "broken.ssd"
    broken.write_text(text)
    problems = validate_ssd(broken)
    assert len(problems) == 2
    assert any("has no connector 'goal_position[9]'" in p for p in problems)
    assert any("size_s must be a positive number, got 'fast'" in p for p in problems)
    line = next(i for i, l in enumerate(text.splitlines(), 1) if 'goal_position[9]' in l)
    assert any(p.startswith(f"{broken}:{line}:") for p in problems)
    with pytest.raises(ScenarioError, match="malformed system"):
        read_ssd(broken)


def test_not_xml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.ssd"
    bad.write_text("<ssd:SystemStructureDescription")
    with pytest.raises(ScenarioError, match="not well-formed XML"):
        read_ssd(bad)
    with pytest.raises(ScenarioError, match="cannot read"):
        read_ssd(tmp_path / "absent.ssd")


def test_packed_ssp_passes_fmpys_schema_validation(stubs, tmp_path):
    from fmpy.ssp.ssd import read_ssd as fmpy_read_ssd

    ssp = pack_ssp(DEFAULT_SYSTEM, tmp_path / "system.ssp", stubs)
    names = [e.name for e in fmpy_read_ssd(str(ssp), validate=True).system.elements]
    assert names == ["controller", "bus", "plant"]


def _agreement(sources, stop_time_s, step_s, tolerance=1e-12):
    reference, _ = simulate_with_fmpy(DEFAULT_SYSTEM, stop_time_s, step_s, sources)
    names = [n for n in reference.dtype.names if n != "time"]
    ours = simulate_like_fmpy(DEFAULT_SYSTEM, stop_time_s, step_s, names, sources)
    assert len(ours) == len(reference)
    assert_allclose(ours["time"], reference["time"], atol=1e-12)
    for name in names:
        assert_allclose(ours[name].astype(float), reference[name].astype(float),
                        rtol=tolerance, atol=tolerance, err_msg=name)
    return reference


def test_fmpy_ssp_and_our_master_agree_on_the_real_system():
    # the three real FMUs, 0.5 s at 2 ms (the bus's and controller's period; fmpy has one step
    # for all). fmpy starts every connector at zero: the controller first sees bus_ok false,
    # then the bus's reading of the zero registers (0 ticks, no pose), and waits, holding the
    # start goals, until the plant's real registers come through. fmpy accumulates time
    # (t += h) where we take n * h, hence 1e-9 rather than 1e-12.
    stop_s, step_s = 0.5, 0.002
    reference, _ = simulate_with_fmpy(DEFAULT_SYSTEM, stop_s, step_s)
    names = [n for n in reference.dtype.names if n != "time"]
    assert {"controller.mode", "bus.bus_ok", "plant.pose[3]"} <= set(names)
    ours = simulate_like_fmpy(DEFAULT_SYSTEM, stop_s, step_s, names + ["controller.waiting"])
    assert len(ours) == len(reference) == round(stop_s / step_s)
    assert_allclose(ours["time"], reference["time"], atol=1e-12)
    for name in names:
        assert_allclose(ours[name].astype(float), reference[name].astype(float),
                        rtol=1e-9, atol=1e-9, err_msg=name)
    # the controller waited for the first two exchanges only, and never faulted
    assert ours["controller.waiting"][:2].all() and not ours["controller.waiting"][2:].any()
    assert (reference["controller.mode"] == 0).all()
    assert reference["bus.bus_ok"].all()
    # the loop carried something: the plant moved (the kick of fmpy's zero goal at the first
    # step, then the controller's goals) and the bus read it
    assert np.ptp(reference["plant.pose[3]"]) > 1e-3
    assert np.ptp(reference["bus.position[1]"][1:]) > 1e-3  # after the zero-register reading
    assert np.ptp(reference["controller.goal_position[1]"]) > 0.0


def test_fmpy_ssp_and_our_master_agree_on_stub_components(stubs):
    reference = _agreement(stubs, 0.02, 0.001)
    # the loop carried something: the stubs' outputs moved away from their zero start
    assert np.ptp(reference["plant.pose[1]"]) > 0.0


BINDING = """        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="plant">
                <ssv:Parameters>
                  <ssv:Parameter name="gain"><ssv:Real value="0.05"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
"""


def test_parameter_bindings_are_applied_like_a_set(stubs, tmp_path):
    from cosim import run_scenario
    from cosim.master.results import compare, read_results

    text = DEFAULT_SYSTEM.read_text()
    plant = text.index('<ssd:Component name="plant"')
    annotations = text.index("<ssd:Annotations>", plant)
    bound = tmp_path / "bound.ssd"
    bound.write_text(text[:annotations].rstrip(" ") + BINDING + "        " + text[annotations:]
                     .replace('source="../fmus', f'source="{DEFAULT_SYSTEM.parent}/../fmus'))
    assert read_ssd(bound).components["plant"].parameters == {"gain": "0.05"}
    from fmpy.ssp.ssd import read_ssd as fmpy_read_ssd
    fmpy_read_ssd(str(pack_ssp(bound, tmp_path / "bound.ssp", stubs)), validate=True)
    runs = {}
    for label, system, sets in (("bound", bound, {}), ("set", DEFAULT_SYSTEM, {"plant.gain": "0.05"}),
                                ("default", DEFAULT_SYSTEM, {})):
        scenario = tmp_path / f"{label}.toml"
        scenario.write_text(f'description = "x"\nsystem = "{system}"\nstop_time_s = 0.01\n'
                            '[record]\nsignals = ["plant.pose[1]", "bus.position[1]"]\n')
        run_scenario(scenario, tmp_path / label, sets=sets, swaps=stubs)
        runs[label] = read_results(tmp_path / label / "results.npy")
    assert compare(runs["bound"], runs["set"], {"default_abs": 0.0, "default_rel": 0.0}) == []
    assert compare(runs["bound"], runs["default"]) != []
