"""Driving modes. Each sees an :class:`~ecodrive.control.types.Observation` and returns a
:class:`~ecodrive.control.modes.base.Recommendation`; none imports a backend, SUMO or the runner."""
