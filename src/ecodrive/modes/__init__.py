"""Driving modes. Each sees an :class:`~ecodrive.control.observation.Observation` and returns a
:class:`~ecodrive.modes.base.Recommendation`; none imports a backend, SUMO or the runner."""
