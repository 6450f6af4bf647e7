"""The robot's geometry, read from its URDF (no PyBullet): wheel radius, track width, footprint.

The planners need the footprint radius and the controller the wheel geometry;
both come from the one URDF in ``assets/`` so nothing is repeated as a constant.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ASSETS = Path(__file__).resolve().parent / "assets"
DEFAULT_URDF = ASSETS / "diff_drive.urdf"

LEFT_WHEEL_JOINT = "left_wheel_joint"
RIGHT_WHEEL_JOINT = "right_wheel_joint"


@dataclass(frozen=True)
class RobotGeometry:
    """What the code needs to know of the robot, in metres."""

    wheel_radius: float
    track_width: float  # distance between the two wheels' contact points
    footprint_radius: float  # radius of the disc about the base that holds every collision shape
    axle_height: float  # height of the base frame above the ground (= wheel radius)
    urdf: Path

    @classmethod
    def from_urdf(cls, path: str | Path = DEFAULT_URDF) -> RobotGeometry:
        path = Path(path)
        root = ET.parse(path).getroot()
        links = {link.get("name"): link for link in root.findall("link")}
        joints = {j.get("name"): j for j in root.findall("joint")}
        try:
            left, right = joints[LEFT_WHEEL_JOINT], joints[RIGHT_WHEEL_JOINT]
        except KeyError as exc:
            raise ValueError(f"{path}: joint {exc.args[0]!r} is missing (needs {LEFT_WHEEL_JOINT}, {RIGHT_WHEEL_JOINT})") from None
        wheel_radius = _cylinder(links[left.find("child").get("link")])[0]
        yl = _xyz(left.find("origin"))[1]
        yr = _xyz(right.find("origin"))[1]
        # Footprint: the horizontal reach of every collision shape of every link from the base axis.
        offsets = {"base_link": (0.0, 0.0)}
        for j in root.findall("joint"):
            o = _xyz(j.find("origin"))
            offsets[j.find("child").get("link")] = (o[0], o[1])
        reach = 0.0
        for name, link in links.items():
            ox, oy = offsets.get(name, (0.0, 0.0))
            for col in link.findall("collision"):
                cx, cy, _ = _xyz(col.find("origin"))
                geom = col.find("geometry")[0]
                if geom.tag == "cylinder":
                    r = float(geom.get("radius"))
                    half_len = float(geom.get("length")) / 2
                    axis = _rotation(_rpy(col.find("origin")))[:, 2]
                    corners = _cylinder_outline(r, half_len, axis)
                    reach = max(reach, max(math.hypot(ox + cx + u, oy + cy + v) for u, v in corners))
                    continue
                if geom.tag == "sphere":
                    extent = float(geom.get("radius"))
                elif geom.tag == "box":
                    sx, sy, _ = (float(v) for v in geom.get("size").split())
                    extent = math.hypot(sx, sy) / 2
                else:
                    raise ValueError(f"{path}: link {name!r}: unsupported collision geometry <{geom.tag}>")
                reach = max(reach, math.hypot(ox + cx, oy + cy) + extent)
        return cls(
            wheel_radius=wheel_radius,
            track_width=abs(yl - yr),
            footprint_radius=reach,
            axle_height=wheel_radius,
            urdf=path,
        )


def ray_start_offset(footprint_radius: float) -> float:
    """Where the lidar's rays start, metres from the base: just outside the robot's footprint, so it never sees itself."""
    return footprint_radius + 0.02


def _xyz(origin) -> tuple[float, float, float]:
    if origin is None or origin.get("xyz") is None:
        return (0.0, 0.0, 0.0)
    x, y, z = (float(v) for v in origin.get("xyz").split())
    return (x, y, z)


def _rpy(origin) -> tuple[float, float, float]:
    if origin is None or origin.get("rpy") is None:
        return (0.0, 0.0, 0.0)
    r, p, y = (float(v) for v in origin.get("rpy").split())
    return (r, p, y)


def _cylinder(link) -> tuple[float, float]:
    geom = link.find("collision/geometry/cylinder")
    if geom is None:
        raise ValueError(f"wheel link {link.get('name')!r} needs a cylinder collision shape")
    return float(geom.get("radius")), float(geom.get("length"))


def _rotation(rpy) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw as a 3×3 rotation matrix."""
    r, p_, y = rpy
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p_), 0, math.sin(p_)], [0, 1, 0], [-math.sin(p_), 0, math.cos(p_)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def _cylinder_outline(radius: float, half_len: float, axis) -> list[tuple[float, float]]:
    """Points bounding a cylinder's shadow on the ground plane, relative to its centre."""
    ax, ay, az = axis
    horiz = math.hypot(ax, ay)
    if horiz < 1e-9:  # upright: a disc
        return [(radius * math.cos(a), radius * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 64, endpoint=False)]
    ux, uy = ax / horiz, ay / horiz  # along the axis, in the plane
    along = half_len * horiz + radius * abs(az)
    across = radius
    return [(sa * along * ux - sb * across * uy, sa * along * uy + sb * across * ux) for sa in (-1, 1) for sb in (-1, 1)]
