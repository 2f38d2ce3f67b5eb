"""Desired slip-tube trajectories qd(t) with their first two derivatives (SI units).

A trajectory is any object with ``evaluate(t) -> (qd, dqd, ddqd)``, each a 3-tuple of
floats: position (m), velocity (m/s) and acceleration (m/s^2) of slip tubes S1..S3 at
time ``t`` (s). Two implementations: :class:`SinusoidalTrajectory` (the paper's
scenario is one, see :func:`paper_trajectory`) and :class:`CallableTrajectory` for
any user-given qd(t) with its derivatives.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from hha_plant import Vector3
from hha_plant.validators import finite_number, vector3

TrajectoryPoint = tuple[Vector3, Vector3, Vector3]


class Trajectory(Protocol):
    """A desired motion: ``evaluate(t)`` returns (qd m, dqd m/s, ddqd m/s^2) at ``t`` s."""

    def evaluate(self, t: float) -> TrajectoryPoint: ...


@dataclass(frozen=True)
class SinusoidalTrajectory:
    """``qd_i(t) = offset_i + amplitude_i sin(omega t + phase_i)`` per slip tube."""

    offset: Vector3
    """Mean position of each slip tube, m."""
    amplitude: Vector3
    """Signed amplitude of each slip tube, m."""
    angular_frequency: float
    """omega, rad/s (shared by the three tubes)."""
    phase: Vector3 = (0.0, 0.0, 0.0)
    """Phase of each slip tube, rad."""

    def __post_init__(self) -> None:
        owner = "SinusoidalTrajectory"
        vector3(owner, "offset", self.offset, unit="m")
        vector3(owner, "amplitude", self.amplitude, unit="m")
        vector3(owner, "phase", self.phase, unit="rad")
        finite_number(
            owner, "angular_frequency", self.angular_frequency, at_least=0.0, unit="rad/s"
        )

    def evaluate(self, t: float) -> TrajectoryPoint:
        """Position (m), velocity (m/s), acceleration (m/s^2) at time ``t`` (s)."""
        w = self.angular_frequency
        o1, o2, o3 = self.offset
        a1, a2, a3 = self.amplitude
        p1, p2, p3 = self.phase
        s1, s2, s3 = math.sin(w * t + p1), math.sin(w * t + p2), math.sin(w * t + p3)
        c1, c2, c3 = math.cos(w * t + p1), math.cos(w * t + p2), math.cos(w * t + p3)
        w2 = w * w
        return (
            (o1 + a1 * s1, o2 + a2 * s2, o3 + a3 * s3),
            (a1 * w * c1, a2 * w * c2, a3 * w * c3),
            (-a1 * w2 * s1, -a2 * w2 * s2, -a3 * w2 * s3),
        )


def paper_trajectory() -> SinusoidalTrajectory:
    """Section 4 of the paper: qd1 = 0.25 - 0.05 sin(pi t), qd2 = 0.15 + 0.05 sin(pi t),
    qd3 = 0.09 + 0.03 cos(pi t) (m)."""
    return SinusoidalTrajectory(
        offset=(0.25, 0.15, 0.09),
        amplitude=(-0.05, 0.05, 0.03),
        angular_frequency=math.pi,
        phase=(0.0, 0.0, math.pi / 2),
    )


@dataclass(frozen=True)
class CallableTrajectory:
    """A user-given trajectory from three callables of time ``t`` (s).

    No numerical differentiation is done: give the derivatives explicitly.
    """

    position: Callable[[float], Vector3]
    """qd(t), m."""
    velocity: Callable[[float], Vector3]
    """dqd/dt (t), m/s."""
    acceleration: Callable[[float], Vector3]
    """d^2qd/dt^2 (t), m/s^2."""

    def evaluate(self, t: float) -> TrajectoryPoint:
        """Position (m), velocity (m/s), acceleration (m/s^2) at time ``t`` (s)."""
        point = (
            tuple(self.position(t)),
            tuple(self.velocity(t)),
            tuple(self.acceleration(t)),
        )
        for name, value in zip(("position", "velocity", "acceleration"), point, strict=True):
            if len(value) != 3 or not all(math.isfinite(v) for v in value):
                raise ValueError(
                    f"CallableTrajectory.{name}({t}) must return 3 finite numbers, got {value!r}"
                )
        return point  # type: ignore[return-value]
