"""One colour per joint, shared by the 3D view (the joint's slip tube) and the traces."""

from __future__ import annotations

RGB = tuple[int, int, int]

JOINT_RGB: tuple[RGB, RGB, RGB] = ((31, 119, 180), (255, 127, 14), (148, 103, 189))
"""Joints 1, 2, 3 (slip tubes S1, S2, S3; q1, q2, q3): blue, orange, purple, RGB 0-255."""


def css(rgb: RGB, alpha: float = 1.0) -> str:
    """The CSS colour of ``rgb`` (0-255) with opacity ``alpha`` (0-1)."""
    r, g, b = rgb
    return f"rgba({r}, {g}, {b}, {alpha:g})"
