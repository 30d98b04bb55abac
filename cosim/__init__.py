"""Co-simulation master: slaves, fixed-step execution, SSP systems, scenarios, results.

The only package that imports fmpy. Entry point: `run_scenario`.
"""
from cosim.errors import ContractError, CosimError, ScenarioError, SimulationError
from cosim.runner import run_scenario

__all__ = ["run_scenario", "CosimError", "ScenarioError", "ContractError", "SimulationError"]
