"""Kinematics of the HHA: loop closure, named points, Jacobians (SI units).

Frames: {O1} is the upper-arm frame (origin O, x1 along the upper arm, y1 normal
to it in the vertical plane of motion); {O0} is the fixed frame with the same
origin, x0 horizontal forward, y0 lateral, z0 up. {O1} is {O0} turned by the
incline (20 deg) about y0, so a point (x1, y1) of {O1} is
(x1 cos i - y1 sin i, 0, x1 sin i + y1 cos i) in {O0}. The mechanism is planar.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from hha_plant import generated_dynamics as gen
from hha_plant.params import ArmParams, check_in_stroke

Point3 = tuple[float, float, float]


@dataclass(frozen=True)
class LinkageAngles:
    """Loop-closure solution at one pose."""

    phi: float
    """Handspike angle of C->B from x1, rad."""
    dphi_dsigma: float
    """d phi / d(q1 + q2), rad/m."""
    theta: float
    """Wrist crank angle between D->F and D->E, rad."""
    dtheta_dq3: float
    """d theta / d q3, rad/m."""
    upper_acos_arg: float
    """Loop-closure acos argument of A-B-C (+-1 = singular), 1."""
    wrist_cos_theta: float
    """cos(theta) of the slider-crank (+-1 = dead point), 1."""


def linkage_angles(q: Sequence[float], p: ArmParams) -> LinkageAngles:
    """Solve both loop closures for positions q (m)."""
    check_in_stroke(q, p)
    c = p.coefficients
    phi, phi1, _, arg = gen.upper_linkage(q[0] + q[1], c)
    s = p.l5 - p.forearm_motor_offset - q[2]
    th, th1, _, cos_th = gen.wrist_linkage(s, c)
    return LinkageAngles(phi, phi1, th, -th1, arg, cos_th)


def points_upper_arm_frame(q: Sequence[float], p: ArmParams) -> dict[str, tuple[float, float]]:
    """Named points (x1, y1) in {O1}, m."""
    check_in_stroke(q, p)
    flat = gen.point_coordinates(q[0], q[1], q[2], p.coefficients, p.l1)
    return {name: (flat[2 * i], flat[2 * i + 1]) for i, name in enumerate(gen.POINT_NAMES)}


def forward_kinematics(q: Sequence[float], p: ArmParams) -> dict[str, Point3]:
    """Positions (x0, y0, z0) in the fixed frame {O0}, m, of the named points.

    O, Q: centres of motors M2, M1 (fixed); A, C: centres of slip tubes S2, S1;
    N, M: their inner ends; B, R: handspike vertices (C is its pin on S1); D: wrist
    pivot at the forearm tip; G: motor M3 centre; F, H: centre and inner end of
    slip tube S3; E: crank pin; I: hand point carrying the payload.
    """
    ci, si = math.cos(p.incline), math.sin(p.incline)
    return {
        name: (x * ci - y * si, 0.0, x * si + y * ci)
        for name, (x, y) in points_upper_arm_frame(q, p).items()
    }


def drawing_points(q: Sequence[float], p: ArmParams) -> dict[str, Point3]:
    """``forward_kinematics(q, p)`` plus the far ends ``A+`` of slip tube S2 and ``C+`` of
    S1 (mirror images of their inner ends N, M about the centres A, C), m: what a drawing
    of the whole tubes needs."""
    pts = dict(forward_kinematics(q, p))
    pts["A+"] = tuple(2 * a - n for a, n in zip(pts["A"], pts["N"], strict=True))  # type: ignore[assignment]
    pts["C+"] = tuple(2 * c - m for c, m in zip(pts["C"], pts["M"], strict=True))  # type: ignore[assignment]
    return pts


def wrist_jacobian(q: Sequence[float], p: ArmParams) -> tuple[Point3, Point3, Point3]:
    """Jacobian d(x0, y0, z0)_I / dq of the hand point I, rows x0, y0, z0, m/m."""
    check_in_stroke(q, p)
    j = gen.wrist_point_jacobian(q[0], q[1], q[2], p.coefficients)
    ci, si = math.cos(p.incline), math.sin(p.incline)
    row_x = tuple(j[k] * ci - j[3 + k] * si for k in range(3))
    row_z = tuple(j[k] * si + j[3 + k] * ci for k in range(3))
    return (row_x, (0.0, 0.0, 0.0), row_z)  # type: ignore[return-value]


def linkage_jacobian(q: Sequence[float], p: ArmParams) -> tuple[Point3, Point3]:
    """Jacobian of the body angles (phi, crank angle) w.r.t. q, rad/m (2x3)."""
    a = linkage_angles(q, p)
    return ((a.dphi_dsigma, a.dphi_dsigma, 0.0), (0.0, 0.0, a.dtheta_dq3))
