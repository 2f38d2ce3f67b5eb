"""3D drawing of the arm from ``hha_plant.forward_kinematics`` (viser scene nodes).

The mechanism is planar (y0 = 0); each rigid member is a cylinder between two named
points of the kinematics (the same members as ``hha_plant.figures``), the motors are
boxes, the hand carries a sphere whose size grows with the payload. :class:`ArmScene`
draws one pose (the measured one, or a translucent ghost of the desired one);
:class:`WristTrails` draws the hand point's actual and desired paths; :class:`Body` the
torso, head and shoulder mount the arm hangs from. Each component keeps the handles of
the nodes it adds and removes them with ``remove()``.
Units: metres in the fixed frame {O0} (x0 forward, z0 up), which is viser's z-up world.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import viser

from dashboard.colours import JOINT_RGB
from hha_plant import ArmParams, drawing_points, forward_kinematics

Point = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]


@dataclass(frozen=True)
class Member:
    """One rigid member drawn as a cylinder between two kinematic points."""

    start: str
    """Point name (of forward_kinematics, or ``A+`` / ``C+``: the far tube ends)."""
    end: str
    """Point name."""
    label: str
    """What it is."""
    colour: tuple[int, int, int]
    """RGB, 0-255."""
    radius: float
    """Drawn radius, m."""


MEMBERS: tuple[Member, ...] = (
    Member("N", "A+", "slip tube S2", JOINT_RGB[1], 0.011),
    Member("C+", "M", "slip tube S1", JOINT_RGB[0], 0.011),
    Member("A", "B", "leg AB", (110, 110, 110), 0.005),
    Member("C", "B", "elbow handspike", (44, 160, 44), 0.007),
    Member("B", "R", "elbow handspike", (44, 160, 44), 0.007),
    Member("C", "D", "forearm C-D", (140, 86, 75), 0.008),
    Member("H", "F", "slip tube S3", JOINT_RGB[2], 0.009),
    Member("E", "F", "rod EF", (110, 110, 110), 0.004),
    Member("D", "E", "wrist crank DE", (140, 86, 75), 0.006),
    Member("D", "I", "hand DI", (150, 150, 160), 0.0035),
)
"""The drawn members, as in ``hha_plant.figures``; the slip tubes in their joint's colour
(``dashboard.colours.JOINT_RGB``, as in the traces), the hand a thin light rod (the
payload sphere at its end marks the hand point I)."""

LABEL_SCALE = 1.6
"""Screen scale of the scene's labels (viser's default text is about 8 px at 1.0)."""

MOTORS: tuple[tuple[str, str, str], ...] = (("Q", "M1", "O"), ("O", "M2", "Q"), ("G", "M3", "D"))
"""(point, motor name, point that gives the motor's axis direction)."""


def segment_pose(a: Point, b: Point) -> tuple[Point, Quaternion, float]:
    """(midpoint m, wxyz quaternion turning +z onto a->b, length m) of a segment.

    Plain floats: the publisher calls this about 800 times a second (two arms at the frame
    rate), where numpy's per-call cost on 3-vectors was most of the drawing time.
    """
    ax, ay, az = a
    bx, by, bz = b
    dx, dy, dz = bx - ax, by - ay, bz - az
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    mid = ((ax + bx) / 2, (ay + by) / 2, (az + bz) / 2)
    if length == 0.0:
        return mid, (1.0, 0.0, 0.0, 0.0), 0.0
    ux, uy, uz = dx / length, dy / length, dz / length
    if uz < -1.0 + 1e-12:  # pointing down: half a turn about x
        return mid, (0.0, 1.0, 0.0, 0.0), length
    # the half-way quaternion (1 + z.u, z x u), normalized; z x u = (-uy, ux, 0)
    w = 1.0 + uz
    norm = math.sqrt(w * w + uy * uy + ux * ux)
    return mid, (w / norm, -uy / norm, ux / norm, 0.0), length


def payload_radius(payload_mass: float) -> float:
    """Drawn radius of the payload sphere, m, for a payload in kg (>= 0)."""
    return 0.012 + 0.008 * max(payload_mass, 0.0) ** (1.0 / 3.0)


class ArmScene:
    """The arm at one pose as viser scene nodes under ``prefix``."""

    def __init__(
        self,
        server: viser.ViserServer,
        params: ArmParams,
        q: Sequence[float],
        prefix: str = "/arm",
        ghost: bool = False,
    ) -> None:
        """params: geometry; q: initial pose, m; ghost: translucent (the desired pose)."""
        self.params = params
        self.prefix = prefix
        scene = server.scene
        pts = drawing_points(q, params)
        opacity = 0.28 if ghost else None
        self._members: list[tuple[Member, viser.CylinderHandle]] = []
        for k, m in enumerate(MEMBERS):
            mid, quat, length = segment_pose(pts[m.start], pts[m.end])
            colour = (170, 170, 190) if ghost else m.colour
            handle = scene.add_cylinder(
                f"{prefix}/member{k}", radius=m.radius * (0.8 if ghost else 1.0), height=length,
                color=colour, opacity=opacity, position=mid, wxyz=quat, radial_segments=16,
                cast_shadow=False, receive_shadow=False,
            )  # fmt: skip
            self._members.append((m, handle))
        self._motors: list[tuple[str, str, viser.BoxHandle]] = []
        self._hand: viser.IcosphereHandle | None = None
        self._labels: dict[str, viser.LabelHandle] = {}
        self._fixed: list[viser.SceneNodeHandle] = []
        if ghost:
            return
        for point, name, towards in MOTORS:
            _, quat, _ = segment_pose(pts[point], pts[towards])
            box = scene.add_box(
                f"{prefix}/{name}", dimensions=(0.05, 0.05, 0.06), color=(40, 40, 48),
                position=pts[point], wxyz=quat, cast_shadow=False, receive_shadow=False,
            )  # fmt: skip
            self._motors.append((point, towards, box))
            # a child of its box (moves with it: no message per frame), above it at the
            # start pose
            self._labels[name] = scene.add_label(
                f"{prefix}/{name}/label", name, position=_unrotate(quat, (0.0, 0.0, 0.045)),
                font_size_mode="screen", font_screen_scale=LABEL_SCALE,
            )  # fmt: skip
        self._hand = scene.add_icosphere(
            f"{prefix}/payload", radius=payload_radius(params.payload_mass),
            color=(214, 39, 40), position=pts["I"], cast_shadow=False, receive_shadow=False,
        )  # fmt: skip
        self._labels["hand"] = scene.add_label(
            f"{prefix}/payload/label", "hand I", position=(0.0, 0.0, 0.04),
            font_size_mode="screen", font_screen_scale=LABEL_SCALE,
        )  # fmt: skip
        self._fixed = _add_rails(scene, params, prefix)

    def update(self, q: Sequence[float], payload_mass: float | None = None) -> None:
        """Move every node to pose q (m); resize the payload sphere if given (kg)."""
        pts = drawing_points(q, self.params)
        for m, handle in self._members:
            mid, quat, _ = segment_pose(pts[m.start], pts[m.end])
            handle.position = mid
            handle.wxyz = quat
        for point, towards, box in self._motors:
            _, quat, _ = segment_pose(pts[point], pts[towards])
            box.position = pts[point]
            box.wxyz = quat
        if self._hand is not None:
            self._hand.position = pts["I"]
            if payload_mass is not None:
                self._hand.radius = payload_radius(payload_mass)


    def remove(self) -> None:
        """Remove every node this arm added."""
        nodes: list[viser.SceneNodeHandle] = list(self._labels.values())  # children first
        nodes += [h for _, h in self._members] + [box for _, _, box in self._motors] + self._fixed
        if self._hand is not None:
            nodes.append(self._hand)
        for node in nodes:
            node.remove()
        self._members, self._motors, self._labels, self._fixed = [], [], {}, []
        self._hand = None


@dataclass(frozen=True)
class BodyGeometry:
    """Where the drawn torso stands beside the arm (the arm's plane is y = 0; the shoulder
    joint is the upper arm's origin O)."""

    torso_size: Point = (0.16, 0.26, 0.42)
    """Depth (x), width (y) and height (z) of the torso box, m."""
    torso_centre: Point = (-0.07, 0.17, -0.17)
    """Centre of the torso box, m: behind the arm as seen by the camera (y > 0), its top
    at the shoulder's height."""
    head_radius: float = 0.075
    """Radius of the head sphere, m."""
    mount_radius: float = 0.028
    """Radius of the shoulder mount (a cylinder from the torso's side to O), m."""


class Body:
    """The humanoid torso, head and shoulder mount the arm hangs from (fixed nodes)."""

    def __init__(
        self, server: viser.ViserServer, geometry: BodyGeometry | None = None,
        prefix: str = "/body",
    ) -> None:  # fmt: skip
        """geometry: sizes and placement (default: :class:`BodyGeometry`)."""
        g = self.geometry = geometry or BodyGeometry()
        scene = server.scene
        cx, cy, cz = g.torso_centre
        _, dy, dz = g.torso_size
        common = {"cast_shadow": False, "receive_shadow": False}
        self.torso = scene.add_box(
            f"{prefix}/torso", dimensions=g.torso_size, color=(200, 196, 188),
            position=g.torso_centre, **common,
        )  # fmt: skip
        top = cz + dz / 2
        self.head = scene.add_icosphere(
            f"{prefix}/head", radius=g.head_radius, color=(206, 202, 194),
            position=(cx, cy, top + 0.03 + g.head_radius), **common,
        )  # fmt: skip
        side = cy - dy / 2  # the torso's side facing the arm
        mid, quat, length = segment_pose((0.0, side, 0.0), (0.0, 0.0, 0.0))
        self.mount = scene.add_cylinder(
            f"{prefix}/shoulder_mount", radius=g.mount_radius, height=length,
            color=(90, 90, 100), position=mid, wxyz=quat, radial_segments=16, **common,
        )  # fmt: skip

    def remove(self) -> None:
        """Remove every node the body added."""
        for node in (self.torso, self.head, self.mount):
            node.remove()


def _add_rails(
    scene: viser.SceneApi, params: ArmParams, prefix: str
) -> list[viser.SceneNodeHandle]:
    """The upper-arm orbits: fixed rails along x1 through O and through Q (their handles)."""
    ci, si = math.cos(params.incline), math.sin(params.incline)
    rails: list[viser.SceneNodeHandle] = []
    for n, y1 in enumerate((0.0, -params.orbit_spacing)):
        xs = (-0.03, params.l0 + 0.03)
        a = (xs[0] * ci - y1 * si, 0.02, xs[0] * si + y1 * ci)
        b = (xs[1] * ci - y1 * si, 0.02, xs[1] * si + y1 * ci)
        mid, quat, length = segment_pose(a, b)
        rails.append(scene.add_cylinder(
            f"{prefix}/orbit{n}", radius=0.004, height=length, color=(150, 150, 150),
            position=mid, wxyz=quat, radial_segments=12, cast_shadow=False,
            receive_shadow=False,
        ))  # fmt: skip
    return rails


def _unrotate(q: Quaternion, v: Point) -> Point:
    """``v`` turned by the inverse of the unit quaternion ``q`` (wxyz): a world offset
    expressed in the frame that ``q`` orients."""
    w, x, y, z = q[0], -q[1], -q[2], -q[3]  # the conjugate
    vx, vy, vz = v
    # t = 2 (q_vec x v); v' = v + w t + q_vec x t
    tx, ty, tz = 2 * (y * vz - z * vy), 2 * (z * vx - x * vz), 2 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


class WristTrails:
    """The hand point I's actual (red) and desired (grey) paths as line segments."""

    def __init__(
        self, server: viser.ViserServer, params: ArmParams, prefix: str = "/trails"
    ) -> None:
        """params: geometry for forward_kinematics."""
        self.params = params
        self._hand: dict[tuple[float, ...], Point] = {}
        self._drawn: list[tuple[float, ...]] = []
        zero = np.zeros((1, 2, 3), dtype=np.float32)
        self.actual = server.scene.add_line_segments(
            f"{prefix}/actual", zero, (214, 39, 40), thickness=3.0, thickness_units="screen"
        )
        self.desired = server.scene.add_line_segments(
            f"{prefix}/desired", zero, (120, 120, 140), thickness=2.0, thickness_units="screen"
        )

    def remove(self) -> None:
        """Remove both trails."""
        self.actual.remove()
        self.desired.remove()

    def update(self, q_path: np.ndarray, qd_path: np.ndarray) -> None:
        """Draw the hand paths of positions (n, 3) m and desired positions (n, 3) m."""
        for handle, path in ((self.actual, q_path), (self.desired, qd_path)):
            if len(path) < 2:
                continue
            pts = np.array(self._hand_points(path))
            handle.points = np.stack([pts[:-1], pts[1:]], axis=1).astype(np.float32)
        # keep the points of the paths just drawn: the next update shares most of them
        self._hand = {q: self._hand[q] for q in self._drawn}
        self._drawn = []

    def _hand_points(self, path: np.ndarray) -> list[Point]:
        """Hand point I (m) of each pose, from forward_kinematics once per distinct pose."""
        out = []
        for q in map(tuple, path.tolist()):
            point = self._hand.get(q)
            if point is None:
                point = self._hand[q] = forward_kinematics(q, self.params)["I"]
            out.append(point)
            self._drawn.append(q)
        return out
