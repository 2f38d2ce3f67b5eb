"""Drawing of the mechanism from the kinematics code (matplotlib, imported lazily).

Not used by the FMU; needs matplotlib.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from hha_plant.kinematics import drawing_points
from hha_plant.params import ArmParams

if TYPE_CHECKING:
    from matplotlib.axes import Axes

#: The paper's desired pose at t = 0 and at t = 0.5 s (extreme of the sine), m.
PAPER_POSE_T0 = (0.25, 0.15, 0.12)
PAPER_POSE_T05 = (0.20, 0.20, 0.09)

# (start, end, label, colour, width) of each drawn member
_MEMBERS = (
    ("N", "A+", "slip tube S2", "tab:blue", 5),
    ("C+", "M", "slip tube S1", "tab:orange", 5),
    ("A", "B", "leg AB", "tab:gray", 2.5),
    ("C", "B", "elbow handspike", "tab:green", 3),
    ("B", "R", None, "tab:green", 3),
    ("C", "D", "forearm C-D", "tab:brown", 3),
    ("H", "F", "slip tube S3", "tab:purple", 5),
    ("E", "F", "rod EF", "tab:gray", 2),
    ("D", "E", "wrist crank DE", "tab:red", 3),
    ("D", "I", "hand DI", "tab:red", 2.5),
)


def _xz(point: tuple[float, float, float]) -> tuple[float, float]:
    return point[0], point[2]


def draw_pose(ax: Axes, q: Sequence[float], p: ArmParams, ghost: bool = False) -> None:
    """Draw the arm at positions q (m) on matplotlib axes ``ax`` in the (x0, z0) plane."""
    pts = drawing_points(q, p)
    alpha = 0.25 if ghost else 1.0
    for start, end, label, colour, width in _MEMBERS:
        (x0, z0), (x1, z1) = _xz(pts[start]), _xz(pts[end])
        ax.plot(
            [x0, x1], [z0, z1], color=colour, lw=width, alpha=alpha,
            solid_capstyle="round", label=None if ghost else label,
        )  # fmt: skip
    # upper-arm orbits (fixed): along x1 through O and through Q
    ci, si = math.cos(p.incline), math.sin(p.incline)
    for y1 in (0.0, -p.orbit_spacing):
        xs = [-0.02, p.l0 + 0.02]
        ax.plot(
            [x * ci - y1 * si for x in xs], [x * si + y1 * ci for x in xs],
            color="k", lw=0.8, ls=":", alpha=alpha,
        )  # fmt: skip
    if ghost:
        return
    for name, marker, size in (("O", "s", 11), ("Q", "s", 11), ("G", "s", 10), ("I", "o", 9)):
        x, z = _xz(pts[name])
        ax.plot(x, z, marker, color="k" if name != "I" else "tab:red", ms=size)
    for name, point in pts.items():
        if name.endswith("+"):
            continue
        x, z = _xz(point)
        ax.plot(x, z, ".", color="k", ms=4)
        ax.annotate(name, (x, z), textcoords="offset points", xytext=(4, 4), fontsize=9)


def draw_geometry(path: Path, q: Sequence[float] | None = None, p: ArmParams | None = None) -> Path:
    """Write a PNG of the mechanism at q (default: the paper's desired pose at t = 0), with a
    ghost at the other extreme of the paper's trajectory. Returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = p or ArmParams()
    q = tuple(q) if q is not None else PAPER_POSE_T0
    fig, ax = plt.subplots(figsize=(8, 7), dpi=110)
    draw_pose(ax, PAPER_POSE_T05, p, ghost=True)
    draw_pose(ax, q, p)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x0 (m), horizontal")
    ax.set_ylabel("z0 (m), up")
    ax.set_title(
        f"HHA geometry at q = ({q[0]:.3f}, {q[1]:.3f}, {q[2]:.3f}) m; "
        f"ghost: q = {PAPER_POSE_T05} m\nupper arm inclined {math.degrees(p.incline):.0f} deg; "
        "O, Q: motors M2, M1 (fixed); G: motor M3; I: hand"
    )
    ax.legend(loc="upper left", fontsize=8)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
