"""Simulation: a scenario, its closed loop assembled and integrated, the results and their metrics."""
