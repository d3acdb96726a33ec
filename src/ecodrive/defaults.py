"""Defaults that several layers share, each defined once here and imported wherever it is used.

A default that only one package uses lives with that package (for example the GLOSA options in
``ecodrive.cases.GlosaOptions``, the reference case in ``ecodrive.cases``); this module holds the ones that a lower
and a higher layer both need, so that neither copies the other's number.

``DEFAULT_SEED`` is the traffic seed of a scenario whose ``[traffic]`` table gives none, of a run asked for no
seed on a scenario without traffic, and the first seed of a sweep on such a scenario: the study's runs and the
sweeps of ``docs/results.md`` (seeds 42-71) start there.
"""

from __future__ import annotations

DEFAULT_SEED = 42
"""The default traffic seed (also SUMO's seed and the seed of the V2V and SPaT loss draws) [-]."""

DEFAULT_TIME_WEIGHT_G_PER_S = 1.5
"""Time weight w [g/s] of the DP and of every mode that prices time (Pass-at-Green, Eco-Stop, Eco-Departure),
so they all trade fuel against time alike.

On the flat, the minimiser of (fuel rate + w) / v for the midsize sedan (paper model) is 9.5 m/s with w = 0,
15.6 m/s (35 mph) with w = 0.25 g/s, 20.1 m/s (45 mph, arlington's highest limit) with 0.62 g/s and 21.7 m/s
with 0.8 g/s; the DP cruises below that minimiser where the kinetic energy of speeding up would be lost at the
next stop or lower limit. With 0.8 g/s the arlington profile cruises 0.5 m/s below the limits on average (at most
1.02 m/s), with 1.5 g/s at the limits except where a stop or a lower limit follows, like the paper's Figure 8.

The value was chosen with the closed loop, and this is said plainly: with 0.8 g/s the V2I case's trip on
arlington took 12 % longer than SUMO's GLOSA-equipped driver (528 s vs 472 s), which no user would accept from an
eco-driving feature; with 1.5 g/s it takes 3 % longer (488 s) and uses as much fuel as with 0.8 g/s (329 g by
the paper model). As a price, 1.5 g/s is 5.4 kg (7.2 L) of fuel per hour, about the fuel cost a driver attaches to
an hour of travel at common values of time."""

STOPPED_SPEED_MPS = 0.1
"""Below this speed a vehicle counts as stopped (the controller's stops and waits, the end of a run, the
stop counts of the reports) [m/s]."""

SENSOR_RANGE_M = 150.0
"""Range of the ego's perception of the vehicles around it (radar/camera): the lead within it is observed [m]."""

COMFORT_ACCEL_MPS2 = 1.5
"""Comfort acceleration limit of planned manoeuvres, the DP's stages and the controller's modes [m/s^2]."""

COMFORT_DECEL_MPS2 = 2.0
"""Comfort deceleration limit (a positive number) of planned manoeuvres, the DP and the modes [m/s^2]."""

JERK_LIMIT_MPS3 = 2.0
"""Comfort jerk limit of the controller's planned profiles and its command [m/s^3]."""
