"""A point-mass closed loop on a straight, flat, single-lane road, for the car-following tests.

Scripted vehicles follow an acceleration script; controlled vehicles run a mode, the safety layer beneath it
and :func:`ecodrive.vehicle.dynamics.step`. Every vehicle broadcasts (speed, realised acceleration) over one
:class:`~ecodrive.sim.v2x.V2VChannel` each step; a controlled vehicle's lead is the nearest vehicle ahead, sensed
exactly (gap, speed) and with its acceleration as received over the channel.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ecodrive.control.safety import SafetyLayer
from ecodrive.control.types import ControllerParams, LeadVehicle, Mode, Observation
from ecodrive.sim.v2x import V2VChannel, V2VChannelParams, V2VMessage
from ecodrive.vehicle import dynamics
from ecodrive.vehicle.fuel import PaperFuelModel
from ecodrive.vehicle.params import VehicleParams

VEHICLE = VehicleParams()
CONTROLLER = ControllerParams()
DT_S = CONTROLLER.control_period_s
SPEED_LIMIT_MPS = 25.0
"""Speed limit of the test road (56 mph), above every lead's speed so that the lead is what limits the ego
[m/s]."""

AccelScript = Callable[[float], float]
"""Commanded acceleration [m/s^2] as a function of the time since the vehicle appeared [s]."""


@dataclass(frozen=True)
class Scripted:
    """A vehicle driven by an acceleration script."""

    id: str
    accel: AccelScript
    speed_mps: float
    """Speed when it appears [m/s]."""
    s_m: float = 0.0
    """Front position when it appears, unless ``ahead_of`` is given [m]."""
    appear_t_s: float = 0.0
    """When it enters the road (a cut-in) [s]."""
    ahead_of: str | None = None
    """Appear with its rear ``gap_m`` ahead of this vehicle's front."""
    gap_m: float = 0.0
    v2v: bool = True
    v2v_until_s: float = math.inf
    """It stops broadcasting at this time (a V2V outage) [s]."""


@dataclass(frozen=True)
class Controlled:
    """A vehicle driven by a mode (with the safety layer)."""

    id: str
    mode: Mode
    speed_mps: float
    s_m: float


@dataclass
class Track:
    """One vehicle's history (NaN before it appears). ``accel_mps2[k]`` is realised over [t_k, t_k + dt]."""

    s_m: np.ndarray
    speed_mps: np.ndarray
    accel_mps2: np.ndarray
    gap_m: np.ndarray
    """Gap to the lead at t_k (NaN without one)."""
    overridden: np.ndarray
    causes: list[str] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)

    @property
    def min_gap_m(self) -> float:
        """Smallest gap to the lead over the run (inf if never behind anyone) [m]."""
        g = self.gap_m[np.isfinite(self.gap_m)]
        return float(g.min()) if g.size else math.inf

    def accel_rms_mps2(self) -> float:
        """RMS of the realised acceleration [m/s^2]."""
        a = self.accel_mps2[np.isfinite(self.accel_mps2)]
        return float(np.sqrt(np.mean(a * a)))

    def fuel_g(self) -> float:
        """Fuel by the paper's eq. (16) model over the run [g]."""
        ok = np.isfinite(self.accel_mps2)
        rate = PaperFuelModel(VEHICLE).rate_g_s(self.speed_mps[ok], self.accel_mps2[ok], 0.0)
        return float(np.sum(rate) * DT_S)

    @property
    def distance_m(self) -> float:
        """Distance driven over the run [m]."""
        s = self.s_m[np.isfinite(self.s_m)]
        return float(s[-1] - s[0])


@dataclass
class Result:
    """Every vehicle's track; ``t_s[k]`` is the time of step k (the last row holds the final state)."""

    t_s: np.ndarray
    tracks: dict[str, Track]
    channel: V2VChannel

    def __getitem__(self, vehicle_id: str) -> Track:
        return self.tracks[vehicle_id]


def simulate(
    scripted: Sequence[Scripted],
    controlled: Sequence[Controlled],
    t_end_s: float,
    channel: V2VChannelParams | None = None,
    seed: int = 0,
    safety: bool = True,
) -> Result:
    """Run the closed loop for ``t_end_s`` at the control period; all vehicles move simultaneously."""
    n = round(t_end_s / DT_S)
    length = VEHICLE.length_m
    chan = V2VChannel(channel, seed)
    layer = SafetyLayer(CONTROLLER, VEHICLE)
    ids = [v.id for v in scripted] + [c.id for c in controlled]
    nan = np.full(n + 1, np.nan)
    tracks = {
        i: Track(
            nan.copy(),
            nan.copy(),
            nan.copy(),
            nan.copy(),
            np.zeros(n + 1, dtype=bool),
            [""] * (n + 1),
            [""] * (n + 1),
        )
        for i in ids
    }
    # state: id -> [s, v, a_prev]
    state: dict[str, list[float]] = {c.id: [c.s_m, c.speed_mps, 0.0] for c in controlled}
    v2v_until = {c.id: math.inf for c in controlled} | {
        v.id: v.v2v_until_s if v.v2v else -1.0 for v in scripted
    }
    for c in controlled:
        c.mode.reset()
    t_appear: dict[str, float] = {}
    for k in range(n + 1):
        t = k * DT_S
        for v in scripted:
            if v.id not in state and t + 1e-9 >= v.appear_t_s:
                s0 = v.s_m if v.ahead_of is None else state[v.ahead_of][0] + v.gap_m + length
                state[v.id] = [s0, v.speed_mps, 0.0]
                t_appear[v.id] = t
        for i, (s, speed, a_prev) in state.items():
            tracks[i].s_m[k] = s
            tracks[i].speed_mps[k] = speed
            if t < v2v_until[i]:
                chan.send(V2VMessage(i, t, speed, a_prev))
        # Leads from the state at t (before anyone moves).
        leads: dict[str, tuple[str, float] | None] = {}
        for i in state:
            ahead = [
                (state[j][0] - length - state[i][0], j) for j in state if j != i and state[j][0] > state[i][0]
            ]
            leads[i] = None if not ahead else (min(ahead)[1], min(ahead)[0])
            if leads[i] is not None:
                tracks[i].gap_m[k] = leads[i][1]  # type: ignore[index]
        if k == n:
            break
        new_state: dict[str, list[float]] = {}
        for c in controlled:
            s, speed, a_prev = state[c.id]
            lead_info = leads[c.id]
            lead = None
            if lead_info is not None:
                j, gap = lead_info
                msg = chan.receive(j, t)
                acc = msg.accel_mps2 if msg is not None else None
                age = t - msg.t_s if msg is not None else 0.0
                lead = LeadVehicle(j, gap, state[j][1], acc, age)
            obs = Observation(
                t_s=t,
                s_m=s,
                speed_mps=speed,
                accel_mps2=a_prev,
                lane_index=0,
                n_lanes=1,
                speed_limit_mps=SPEED_LIMIT_MPS,
                lead=lead,
            )
            rec = c.mode.decide(obs)
            if safety:
                res = layer.apply(obs, rec.accel_mps2)
                a_cmd, tracks[c.id].overridden[k], tracks[c.id].causes[k] = (
                    res.accel_mps2,
                    res.overridden,
                    res.cause,
                )
            else:
                a_cmd = rec.accel_mps2
            tracks[c.id].reasons[k] = rec.reason
            s1, v1, a1 = dynamics.step(VEHICLE, s, speed, a_cmd, 0.0, DT_S)
            new_state[c.id] = [s1, v1, a1]
            tracks[c.id].accel_mps2[k] = a1
        for v in scripted:
            if v.id not in state:
                continue
            s, speed, _ = state[v.id]
            s1, v1, a1 = dynamics.step(VEHICLE, s, speed, v.accel(t - t_appear[v.id]), 0.0, DT_S)
            new_state[v.id] = [s1, v1, a1]
            tracks[v.id].accel_mps2[k] = a1
        state = new_state
    return Result(np.arange(n + 1) * DT_S, tracks, chan)


# ----------------------------------------------------------------------------------------------------
# The lead-behaviour catalogue. Each returns the scripted vehicles for an ego "ego" starting at s = 0 at 20
# m/s, ``gap_m`` behind the first lead (its steady-following gap).

EGO_SPEED_MPS = 20.0


def steady(gap_m: float) -> list[Scripted]:
    """A lead at a constant 20 m/s."""
    return [Scripted("lead", lambda t: 0.0, EGO_SPEED_MPS, s_m=gap_m + VEHICLE.length_m)]


def sinusoid_accel(amplitude_mps: float, period_s: float, start_s: float = 5.0) -> AccelScript:
    """Speed v0 + A sin(2 pi (t - start) / T) after ``start_s``: acceleration A w cos(w (t - start))."""
    w = 2.0 * math.pi / period_s
    return lambda t: 0.0 if t < start_s else amplitude_mps * w * math.cos(w * (t - start_s))


def sinusoid(gap_m: float, amplitude_mps: float = 1.5, period_s: float = 5.0) -> list[Scripted]:
    """An erratic lead: +-1.5 m/s around 20 m/s at a 5 s period (+-1.9 m/s^2)."""
    return [
        Scripted("lead", sinusoid_accel(amplitude_mps, period_s), EGO_SPEED_MPS, s_m=gap_m + VEHICLE.length_m)
    ]


def stop_and_go_accel(t: float) -> float:
    """20 m/s; brake at 2 m/s^2 to a stop (t = 5-15 s), wait 10 s, accelerate at 1.5 m/s^2 back to 20 m/s;
    every 50 s."""
    u = t % 50.0
    if 5.0 <= u < 15.0:
        return -2.0
    if 25.0 <= u < 25.0 + 20.0 / 1.5:
        return 1.5
    return 0.0


def stop_and_go(gap_m: float) -> list[Scripted]:
    """Stop-and-go lead (see :func:`stop_and_go_accel`)."""
    return [Scripted("lead", stop_and_go_accel, EGO_SPEED_MPS, s_m=gap_m + VEHICLE.length_m)]


def emergency_brake(gap_m: float) -> list[Scripted]:
    """The lead brakes at -8 m/s^2 (the vehicle limit) from 20 m/s to a stop at t = 5 s."""
    return [
        Scripted("lead", lambda t: -8.0 if t >= 5.0 else 0.0, EGO_SPEED_MPS, s_m=gap_m + VEHICLE.length_m)
    ]


def cut_in(gap_m: float) -> list[Scripted]:
    """At t = 5 s a car at 17 m/s cuts in 10 m ahead of the ego and brakes at 1.5 m/s^2 for 3 s."""
    return [
        Scripted("lead", lambda t: 0.0, EGO_SPEED_MPS, s_m=gap_m + VEHICLE.length_m),
        Scripted(
            "cutter",
            lambda t: -1.5 if t < 3.0 else 0.0,
            17.0,
            appear_t_s=5.0,
            ahead_of="ego",
            gap_m=10.0,
        ),
    ]


CATALOGUE: dict[str, Callable[[float], list[Scripted]]] = {
    "steady": steady,
    "sinusoid": sinusoid,
    "stop_and_go": stop_and_go,
    "emergency_brake": emergency_brake,
    "cut_in": cut_in,
}


def follow(
    mode: Mode,
    behaviour: str,
    t_end_s: float = 60.0,
    channel: V2VChannelParams | None = None,
    gap_m: float | None = None,
    seed: int = 0,
) -> Result:
    """One ego ("ego") running ``mode`` behind a catalogue behaviour, starting in steady following."""
    if gap_m is None:
        gap_m = mode.desired_gap_m(EGO_SPEED_MPS)  # type: ignore[attr-defined]
    return simulate(
        CATALOGUE[behaviour](gap_m), [Controlled("ego", mode, EGO_SPEED_MPS, 0.0)], t_end_s, channel, seed
    )


def platoon(modes: Sequence[Mode], leader_accel: AccelScript, t_end_s: float) -> Result:
    """A scripted leader "v0" at 20 m/s and one follower "v1".."vN" per mode, each at its steady-following
    gap."""
    s = 0.0
    scripted = [Scripted("v0", leader_accel, EGO_SPEED_MPS, s_m=s)]
    controlled = []
    for i, mode in enumerate(modes, start=1):
        s -= mode.desired_gap_m(EGO_SPEED_MPS) + VEHICLE.length_m  # type: ignore[attr-defined]
        controlled.append(Controlled(f"v{i}", mode, EGO_SPEED_MPS, s))
    return simulate(scripted, controlled, t_end_s)


def observation(
    speed_mps: float = 20.0,
    lead: LeadVehicle | None = None,
    t_s: float = 0.0,
    **kw: object,
) -> Observation:
    """A hand-made observation on a two-lane road (ego in the right lane unless ``lane_index`` is given)."""
    base: dict[str, object] = {
        "t_s": t_s,
        "s_m": 100.0,
        "speed_mps": speed_mps,
        "accel_mps2": 0.0,
        "lane_index": 0,
        "n_lanes": 2,
        "speed_limit_mps": SPEED_LIMIT_MPS,
        "lead": lead,
        "lane_change_allowed_left": True,
    }
    base.update(kw)
    return Observation(**base)  # type: ignore[arg-type]
