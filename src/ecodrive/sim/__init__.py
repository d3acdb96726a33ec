"""Simulation backends (SUMO, kinematic) and the closed-loop runner."""
