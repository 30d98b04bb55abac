"""Role contracts: a swapped FMU that lacks a variable or has the wrong causality, type or
unit is refused before the first step, with every mismatch listed."""
import pytest

from cosim import ContractError, run_scenario
from cosim.master.contracts import CONTRACTS, canonical_unit, check_contract
from cosim.master.paths import DEFAULT_SYSTEM
from cosim.master.slave import FmuSlave
from cosim.master.stubs import build_stub_fmu


@pytest.fixture()
def scenario(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(f'description = "tiny"\nsystem = "{DEFAULT_SYSTEM}"\nstop_time_s = 0.004\n'
                    '[record]\nsignals = ["plant.pose[1]"]\n')
    return path


def test_stubs_satisfy_their_contracts(stubs):
    for role, fmu in stubs.items():
        assert check_contract(role, FmuSlave(role, fmu).variables()) == []


def test_every_kind_of_mismatch_is_listed(tmp_path):
    broken = build_stub_fmu("bus", tmp_path, drop=["cycle_time", "velocity[3]"], change={
        "position[2]": {"causality": "input"},
        "error_count": {"type": "Real", "unit": "1"},
        "current[4]": {"unit": "mA"},
    })
    problems = check_contract("bus", FmuSlave("bus", broken).variables())
    assert sorted(problems) == sorted([
        "missing output cycle_time (Real, s)",
        "missing output velocity[3] (Real, rad/s)",
        "position[2]: causality input, expected output",
        "error_count: type Real, expected Integer",
        "current[4]: unit 'mA', expected 'A'",
    ])


def test_swapped_fmu_is_refused_before_the_first_step(stubs, scenario, tmp_path):
    broken = build_stub_fmu("controller", tmp_path / "broken", drop=["mode"],
                            change={"tau_diff[6]": {"unit": "N"}})
    out = tmp_path / "out"
    swaps = dict(stubs, controller=broken)
    with pytest.raises(ContractError) as caught:
        run_scenario(scenario, out, swaps=swaps)
    message = str(caught.value)
    assert "controller (" in message and "missing output mode (Integer)" in message
    assert "tau_diff[6]: unit 'N', expected 'N.m'" in message
    assert len(caught.value.problems) == 2
    assert not out.exists()  # nothing ran, nothing written


def test_a_connected_variable_the_contract_does_not_cover_is_checked_too(stubs, tmp_path):
    from cosim.master.runner import contract_problems
    from cosim.master.ssd import read_ssd

    system = read_ssd(DEFAULT_SYSTEM)
    system.connections[0] = type(system.connections[0])("controller.extra_out", "bus.goal_position[1]")
    slaves = {role: FmuSlave(role, fmu) for role, fmu in stubs.items()}
    problems = contract_problems(slaves, system)
    assert len(problems) == 1 and "no variable extra_out" in problems[0]


def test_unit_spellings():
    assert canonical_unit("N·m") == canonical_unit("N m") == canonical_unit("Nm") == "N.m"
    assert canonical_unit("") is None


def test_the_trivial_fmu_is_refused_as_a_bus(stubs, scenario):
    from cosim.master.paths import FMU_BUILD_DIR

    with pytest.raises(ContractError) as caught:
        run_scenario(scenario, swaps=dict(stubs, bus=FMU_BUILD_DIR / "Trivial.fmu"))
    problems = [p for p in caught.value.problems if p.startswith("bus (Trivial.fmu): missing")]
    assert len(problems) == len(CONTRACTS["bus"])
    # and the wiring: every connection end at the bus is named too
    assert any("connection bus.position[1] -> controller.position[1]: no variable position[1]" in p
               for p in caught.value.problems)
