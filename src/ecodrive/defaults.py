"""Defaults that several layers share, each defined once here.

``DEFAULT_SEED`` is the traffic seed of a scenario whose ``[traffic]`` table gives none, of a run asked for no
seed on a scenario without traffic, and the first seed of a sweep on such a scenario: the study's runs and the
sweeps of ``docs/results.md`` (seeds 42-71) start there.
"""

from __future__ import annotations

DEFAULT_SEED = 42
"""The default traffic seed (also SUMO's seed and the seed of the V2V and SPaT loss draws) [-]."""
