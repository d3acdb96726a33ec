"""Tests of the V2V channel, the car-following modes (ACC, CACC, Eco-CACC), the leader monitor, the
lane-change decision and the safety layer, on a point-mass closed loop (:mod:`.harness`)."""
