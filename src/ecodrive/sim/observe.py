"""Observations: the backend's ground truth -> the controller's :class:`Observation`.

:class:`ObservationBuilder` is what the ego knows each control step: the lead within sensor range and its
acceleration over the V2V channel (latency, loss), SPaT within V2I range (with its faults), the next signal,
STOP sign and speed limit from the map (electronic horizon), and the next light's state read by the camera within
``camera_range_m`` (:data:`CAMERA_RANGE_M` by default) from the backend's ground truth
(``Observation.perceived_signal``): the controller checks SPaT against it and falls back on it.
"""

from __future__ import annotations

import math

import numpy as np

from ecodrive.control.types import (
    ControllerParams,
    Neighbour,
    Observation,
    PerceivedSignal,
    SignalAhead,
    StopSignAhead,
)
from ecodrive.route import Route
from ecodrive.sim.backend import EgoView, OtherVehicle
from ecodrive.sim.v2x import (
    SpatFaults,
    V2VChannel,
    V2VChannelParams,
    V2VMessage,
    lead_from_view,
    spat_from_views,
)

CAMERA_RANGE_M = 80.0
"""Range within which the ego's camera reads the state of the next traffic light. An assumption in the middle of
the 60-100 m over which front cameras recognise traffic lights; with less, the SPaT fallback brakes earlier
(it stays able to stop at a light out of view), it is not less safe [m]."""


def _neighbour(o: OtherVehicle | None) -> Neighbour | None:
    return None if o is None else Neighbour(o.id, o.gap_m, o.speed_mps)


class ObservationBuilder:
    """Turns the backend's ground truth into the controller's :class:`Observation`: the lead within sensor range,
    its acceleration over the V2V channel (latency, loss), SPaT within V2I range (with its faults), the next
    signal and STOP sign from the map, the next light's state within camera range."""

    def __init__(
        self,
        route: Route,
        params: ControllerParams,
        channel: V2VChannel | None = None,
        spat_faults: SpatFaults | None = None,
        seed: int = 0,
        camera_range_m: float = CAMERA_RANGE_M,
    ) -> None:
        if not camera_range_m >= 0.0:
            raise ValueError(f"camera_range_m must be >= 0, got {camera_range_m!r}")
        self.route = route
        self.params = params
        self.channel = channel or V2VChannel(V2VChannelParams(), seed=seed)
        self.spat_faults = spat_faults
        self.camera_range_m = camera_range_m
        """The camera reads the next light's state within this distance of its stop line [m]."""
        self._rng = np.random.default_rng(seed + 7919)
        self._faults = spat_faults if spat_faults is not None else SpatFaults()
        self._route_length_m = route.length_m

    def broadcast(self, view: EgoView) -> None:
        """The lead's V2V message of this simulation step onto the channel (the lead broadcasts at the
        simulation's rate, whatever the ego's control period)."""
        o = view.lead
        if (
            o is not None
            and o.v2v
            and o.gap_m <= self.params.sensor_range_m
            and o.gap_m <= self.params.v2v_range_m
        ):
            self.channel.send(V2VMessage(o.id, view.t_s, o.speed_mps, o.accel_mps2))

    def build(self, view: EgoView) -> Observation:
        """The observation of one step (this step's V2V message is broadcast first)."""
        route, params = self.route, self.params
        t, s = view.t_s, view.s_m
        lead = None
        o = view.lead
        if o is not None and o.gap_m <= params.sensor_range_m:
            if o.v2v:
                if o.gap_m <= params.v2v_range_m:
                    self.channel.send(V2VMessage(o.id, t, o.speed_mps, o.accel_mps2))
                lead = lead_from_view(o, self.channel.receive(o.id, t), t)
            else:
                lead = lead_from_view(o, None, t)
        stop = route.next_stop_sign(s - 0.5)
        stop_ahead = StopSignAhead(stop.id, stop.position_m - s) if stop is not None else None
        n_lanes = route.lanes_per_direction
        signals = view.signals
        spat = (
            spat_from_views(signals, t, params.spat_range_m, faults=self._faults, rng=self._rng)
            if signals
            else ()
        )
        nxt = route.next_speed_limit(s)
        sig = route.next_signal(s)
        seen = None
        if signals and 0.0 <= signals[0].distance_m <= self.camera_range_m:
            first = signals[0]
            seen = PerceivedSignal(first.signal_id, first.state, first.distance_m)
        lane = view.lane_index
        return Observation(
            next_speed_limit_mps=nxt[1] if nxt else None,
            next_speed_limit_distance_m=(nxt[0] - s) if nxt else math.inf,
            t_s=t,
            s_m=s,
            speed_mps=view.speed_mps,
            accel_mps2=view.accel_mps2,
            lane_index=lane,
            n_lanes=n_lanes,
            speed_limit_mps=route.speed_limit_at(s),
            grade_rad=route.grade_at(s),
            route_length_m=self._route_length_m,
            lead=lead,
            spat=spat,
            next_stop_sign=stop_ahead,
            junction_clear=view.junction_clear,
            left_leader=_neighbour(view.left_leader),
            left_follower=_neighbour(view.left_follower),
            right_leader=_neighbour(view.right_leader),
            right_follower=_neighbour(view.right_follower),
            lane_change_allowed_left=lane < n_lanes - 1,
            lane_change_allowed_right=lane > 0,
            next_signal=SignalAhead(sig.id, sig.position_m - s) if sig is not None else None,
            perceived_signal=seen,
        )
