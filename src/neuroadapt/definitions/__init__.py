"""Definitions: the plant models, actuators, sensors, references and control laws (data and pure functions)."""
