"""Co-simulation master: slaves, fixed-step execution, SSP systems, scenarios, results.

The only package that imports fmpy. Entry point: `run_scenario`.
"""
from cosim.master.errors import ContractError, CosimError, ScenarioError, SimulationError
from cosim.master.runner import run_scenario

__all__ = ["run_scenario", "CosimError", "ScenarioError", "ContractError", "SimulationError"]
