"""Frames of the paper's machine (docs/model.md section 2) as functions of a design.

World frame x0-y0: origin O at the intersection of the slider axes. Table
frame T: y along the table axis r3 = (cos theta1, sin theta1), x = y rotated by
-90 deg; its origin is at O when rho3 = 0 and moves by rho3 * r3.
"""

from __future__ import annotations

import math

import numpy as np

from pkm.paper.design import Design

__all__ = ["slider_axes_world", "table_angle", "table_rotation", "world_to_table", "table_to_world"]


def table_angle(design: Design) -> float:
    """Rotation angle of T's x axis from x0, rad: theta1 - pi/2."""
    return design.theta1 - math.pi / 2


def table_rotation(design: Design) -> np.ndarray:
    """2x2 rotation whose columns are T's x and y axes in world coordinates."""
    t = design.theta1
    return np.array([[math.sin(t), math.cos(t)], [-math.cos(t), math.sin(t)]])


def slider_axes_world(design: Design) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World-frame unit vectors (r1, r2, r3): slider 1, slider 2, table axes."""
    t, g = design.theta1, design.gamma1
    a1, a2 = t - math.pi - g, t - math.pi + g
    return (
        np.array([math.cos(a1), math.sin(a1)]),
        np.array([math.cos(a2), math.sin(a2)]),
        np.array([math.cos(t), math.sin(t)]),
    )


def world_to_table(design: Design, point_world, rho3=0.0) -> np.ndarray:
    """Coordinates in T (m) of world points (..., 2) for table position rho3 (m)."""
    r3 = slider_axes_world(design)[2]
    p = np.asarray(point_world, float) - np.asarray(rho3, float)[..., None] * r3
    return p @ table_rotation(design)


def table_to_world(design: Design, point_table, rho3=0.0) -> np.ndarray:
    """World coordinates (m) of points given in T (..., 2) for table position rho3 (m)."""
    r3 = slider_axes_world(design)[2]
    return np.asarray(point_table, float) @ table_rotation(design).T + np.asarray(rho3, float)[..., None] * r3
