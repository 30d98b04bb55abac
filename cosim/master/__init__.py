"""The co-simulation master: slaves, fixed-step execution, SSP systems, scenarios, results.

See docs/master.md and docs/architecture.md."""
