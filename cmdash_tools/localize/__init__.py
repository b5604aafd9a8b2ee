"""Runs and the onboard localization: percepts from the vision, the core's Monte Carlo filter, scoring."""
