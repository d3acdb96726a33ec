"""The study's cases and the Monte Carlo sweeps."""
