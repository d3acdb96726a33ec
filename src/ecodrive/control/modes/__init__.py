"""Driving modes. Each sees an :class:`~ecodrive.control.types.Observation` and returns a
:class:`~ecodrive.control.types.Decision` (the :class:`~ecodrive.control.types.Mode` protocol); each is found by
name in :mod:`ecodrive.control.modes.registry`; none imports a backend, SUMO or the runner."""
