"""The robot, read from its URDF (no PyBullet): wheels, footprint, mass and limits.

Everything the code knows of the robot comes from one URDF: the planners need
the footprint, the controller and the prediction the limits, the simulation the
wheel joints and motor torque. ``[robot] model`` in a world file names it:
``"disc"`` (the default, ``assets/diff_drive.urdf``), ``"jackal"``
(``assets/jackal.urdf``) or the path of a URDF (docs/world-format.md,
"[robot] model").

What is read, and the rules (each documented in docs/world-format.md):

* the drive wheels: two continuous joints — ``left_wheel_joint`` and
  ``right_wheel_joint`` if the URDF has them, else its only two continuous
  joints (left is the one at larger y) — on one axle, turning about +y, each
  with a cylinder collision shape (its radius is the wheel radius);
* the track: the distance between the two wheel joints;
* the footprint: every collision shape seen from above, as the smaller of the
  disc about the base that holds them all and the axis-aligned rectangle that
  holds them all (a rectangle may sit off the base: ``Footprint.offset``);
* the mass: the sum of every link's ``<inertial><mass>``;
* the maximum wheel speed ω_w: the wheel joints' ``<limit velocity>`` (rad/s),
  so v_max = ω_w·r and ω_max = 2·v_max / track (one wheel forward, one back);
* the wheel torque τ: the wheel joints' ``<limit effort>`` (N·m) when given,
  else sized from the mass, τ = m·RATED_ACCELERATION·r (the two motors could
  give the robot twice RATED_ACCELERATION);
* the acceleration limit the controller keeps to: a_max = min(τ / (m·r), μ·g / 2)
  — half of what the two motors could give the mass and half of what the drive
  wheels' friction μ allows, the headroom that keeps the wheels from slipping
  under the wheels' own inertia and the load shifting as the robot pitches —
  and the yaw acceleration 2·a_max / track (each wheel's rim at most a_max);
* ``<pybullet cylinders="implicit"/>`` under ``<robot>``: load cylinders as
  true cylinders (PyBullet's URDF_USE_IMPLICIT_CYLINDER) rather than PyBullet's
  default faceted hulls, which roll bumpily under a heavy robot.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

ASSETS = Path(__file__).resolve().parent / "assets"
DEFAULT_URDF = ASSETS / "diff_drive.urdf"
#: The robots shipped with the package, by the name ``[robot] model`` gives them.
MODELS = {"disc": DEFAULT_URDF, "jackal": ASSETS / "jackal.urdf"}
DEFAULT_MODEL = "disc"
#: The field of view (degrees) of the shipped robots' lidars, which ``rna-bullet import --robot`` writes
#: into ``[sensor] fov``: the Jackal carries a 270° lidar (as in the BARN challenge). A URDF's: 360.
LIDAR_FOV = {"disc": 360.0, "jackal": 270.0}

LEFT_WHEEL_JOINT = "left_wheel_joint"
RIGHT_WHEEL_JOINT = "right_wheel_joint"

GRAVITY = 9.81  # m/s², as the simulation's
#: The acceleration limit the wheel torque is sized for when a URDF states no ``<limit effort>`` (m/s²):
#: 0 → 2 m/s in 0.5 s, and a stop from 2 m/s within 0.5 m.
RATED_ACCELERATION = 4.0
MAX_URDF_BYTES = 2**20


class RobotModelError(ValueError):
    """A robot model that cannot be used; the message is one line saying what is wrong."""


@dataclass(frozen=True)
class Footprint:
    """The robot's outline on the ground, in its base frame (x forward, y left), metres.

    A disc of ``radius`` about the base, or a rectangle ``length`` (along x) by
    ``width`` (along y) whose centre is ``offset`` from the base.
    """

    kind: str  # "disc" or "rectangle"
    radius: float = 0.0
    length: float = 0.0
    width: float = 0.0
    offset: tuple[float, float] = (0.0, 0.0)

    @property
    def circumscribed_radius(self) -> float:
        """The radius of the smallest disc about the base that holds the footprint."""
        if self.kind == "disc":
            return self.radius
        hx, hy = self.length / 2, self.width / 2
        return math.hypot(abs(self.offset[0]) + hx, abs(self.offset[1]) + hy)

    @property
    def inscribed_radius(self) -> float:
        """The radius of the largest disc about the base inside the footprint (Nav2's inscribed radius)."""
        if self.kind == "disc":
            return self.radius
        return max(0.0, min(self.length / 2 - abs(self.offset[0]), self.width / 2 - abs(self.offset[1])))

    def polygon(self, sides: int = 32) -> np.ndarray:
        """The outline as a counter-clockwise convex polygon (K, 2) in the base frame: the rectangle's
        four corners, or for a disc the regular ``sides``-gon that circumscribes it (so it holds the disc)."""
        if self.kind == "disc":
            a = (np.arange(sides) + 0.5) * (2 * math.pi / sides)
            r = self.radius / math.cos(math.pi / sides)
            return np.column_stack([r * np.cos(a), r * np.sin(a)]) + np.asarray(self.offset)
        hx, hy = self.length / 2, self.width / 2
        return np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]) + np.asarray(self.offset)


@dataclass(frozen=True)
class RobotModel:
    """What the code needs to know of the robot, in metres, kilograms, seconds and radians."""

    wheel_radius: float
    track_width: float  # distance between the two wheels' contact points
    footprint_radius: float  # radius of the disc about the base that holds every collision shape
    axle_height: float  # height of the base frame above the ground (= wheel radius)
    urdf: Path
    footprint: Footprint | None = None  # None only for a model made in code: a disc of footprint_radius
    mass: float = 0.0  # kg, every link's
    max_wheel_speed: float = math.inf  # rad/s, each wheel
    wheel_torque: float = 0.0  # N·m, each wheel's motor
    wheel_friction: float = 1.0  # the drive wheels' lateral friction (the ground's is 1)
    left_joint: str = LEFT_WHEEL_JOINT
    right_joint: str = RIGHT_WHEEL_JOINT
    implicit_cylinders: bool = False  # <pybullet cylinders="implicit"/>: true cylinders in the simulation

    @property
    def outline(self) -> Footprint:
        return self.footprint or Footprint("disc", radius=self.footprint_radius)

    @property
    def inscribed_radius(self) -> float:
        return self.outline.inscribed_radius

    @property
    def max_speed(self) -> float:
        """v_max = ω_w · r (m/s)."""
        return self.max_wheel_speed * self.wheel_radius

    @property
    def max_yaw_rate(self) -> float:
        """ω_max = 2·v_max / track (rad/s): the wheels at full speed, one forward, one back."""
        return 2.0 * self.max_speed / self.track_width

    @property
    def max_acceleration(self) -> float:
        """a_max = min(τ / (m·r), μ·g / 2) (m/s²): half of what the two motors could give the mass, and half
        the traction limit (see the module docstring)."""
        if self.mass <= 0:
            return math.inf
        return min(self.wheel_torque / (self.mass * self.wheel_radius), self.wheel_friction * GRAVITY / 2)

    @property
    def max_yaw_acceleration(self) -> float:
        """2·a_max / track (rad/s²): each wheel's rim accelerates at most a_max."""
        return 2.0 * self.max_acceleration / self.track_width

    def stopping_distance(self, speed: float) -> float:
        """v² / (2·a_max): how far the robot rolls while it brakes from ``speed`` at its limit."""
        return speed * speed / (2.0 * self.max_acceleration)

    @classmethod
    def from_urdf(cls, path: str | Path = DEFAULT_URDF) -> RobotModel:
        """Read a URDF (cached by path and modification time); :class:`RobotModelError` on anything unusable."""
        path = Path(path)
        try:
            st = os.stat(path)
        except FileNotFoundError:
            raise RobotModelError(f"no such URDF file {str(path)!r}") from None
        except (OSError, ValueError) as exc:
            raise RobotModelError(f"URDF {str(path)!r} cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
        return _read_urdf(path, st.st_mtime_ns, st.st_size)


#: The name the loop and the planners still use (one class: a robot's geometry is part of its model).
RobotGeometry = RobotModel


def model_path(model: str, base: str | Path | None = None) -> Path:
    """The URDF of ``[robot] model``: a shipped robot's by name, else a path, relative to ``base`` (a folder)."""
    if model in MODELS:
        return MODELS[model]
    p = Path(model)
    if not p.is_absolute() and base is not None:
        p = Path(base) / p
    return p


def lidar_fov(model: str) -> float:
    """The lidar's field of view (degrees) of ``[robot] model``: a shipped robot's (LIDAR_FOV), else 360."""
    return LIDAR_FOV.get(model, 360.0)


def load_model(model: str = DEFAULT_MODEL, base: str | Path | None = None) -> RobotModel:
    """The :class:`RobotModel` of ``[robot] model`` (see :func:`model_path`); :class:`RobotModelError` otherwise."""
    return RobotModel.from_urdf(model_path(model, base))


@lru_cache(maxsize=32)
def _read_urdf(path: Path, _mtime_ns: int, size: int) -> RobotModel:
    name = str(path)
    if not path.is_file():
        raise RobotModelError(f"URDF {name!r} is not a regular file")
    if size > MAX_URDF_BYTES:
        raise RobotModelError(f"URDF {name!r}: {size:,} bytes exceed the limit of {MAX_URDF_BYTES:,} bytes")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise RobotModelError(f"URDF {name!r} is not XML ({exc})") from None
    except (OSError, UnicodeError, ValueError, RecursionError) as exc:
        raise RobotModelError(f"URDF {name!r} cannot be read ({exc})") from None
    try:
        return _model(root, path)
    except RobotModelError as exc:
        raise RobotModelError(f"URDF {name!r}: {exc}") from None


def _model(root, path: Path) -> RobotModel:
    if root.tag != "robot":
        raise RobotModelError(f"the root element is <{root.tag}>, not <robot>")
    links = {}
    for link in root.findall("link"):
        if not link.get("name"):
            raise RobotModelError("a <link> without a name")
        links[link.get("name")] = link
    if not links:
        raise RobotModelError("no <link>")
    joints = {}
    for j in root.findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        if not j.get("name") or parent is None or child is None or parent.get("link") not in links or child.get("link") not in links:
            raise RobotModelError(f"joint {j.get('name')!r} needs a name and a <parent link> and <child link> among the links")
        joints[j.get("name")] = j
    children = {j.find("child").get("link"): j for j in joints.values()}
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise RobotModelError(f"the links must form one tree with one root, found roots {sorted(roots)}")
    frames = _link_frames(roots[0], joints, links)

    mass = 0.0
    for n, link in links.items():
        m = link.find("inertial/mass")
        value = _float(m.get("value") if m is not None else None, f"link {n!r}: <inertial><mass value>")
        if value is None or value <= 0:
            raise RobotModelError(f"link {n!r} has no positive <inertial><mass value> (every link needs its mass)")
        mass += value

    left, right = _wheel_joints(joints)
    wheel = {}
    for side, j in (("left", left), ("right", right)):
        child = j.find("child").get("link")
        if j.find("parent").get("link") != roots[0]:
            raise RobotModelError(f"wheel joint {j.get('name')!r} must hang from the root link {roots[0]!r}")
        geom = links[child].find("collision/geometry/cylinder")
        if geom is None:
            raise RobotModelError(f"wheel link {child!r} needs a cylinder collision shape (its radius is the wheel's)")
        radius = _float(geom.get("radius"), f"wheel link {child!r}: cylinder radius")
        if radius is None or radius <= 0:
            raise RobotModelError(f"wheel link {child!r}: the cylinder radius must be a positive number")
        rot, pos = frames[child]
        axis = rot @ np.array(_floats(j.find("axis"), "xyz", (1.0, 0.0, 0.0), f"joint {j.get('name')!r}: axis"))
        axis = axis / max(np.linalg.norm(axis), 1e-12)
        if axis[1] < 1 - 1e-6:
            raise RobotModelError(f"wheel joint {j.get('name')!r} must turn about the base's +y axis (so a positive speed drives forward), "
                                  f"its axis is ({axis[0]:.3g}, {axis[1]:.3g}, {axis[2]:.3g})")
        limit = j.find("limit")
        velocity = _float(limit.get("velocity") if limit is not None else None, f"joint {j.get('name')!r}: <limit velocity>")
        if velocity is None or velocity <= 0:
            raise RobotModelError(f"wheel joint {j.get('name')!r} needs a positive <limit velocity=...> in rad/s "
                                  "(the robot's maximum speed is read from it)")
        effort = _float(limit.get("effort"), f"joint {j.get('name')!r}: <limit effort>")
        friction = links[child].find("contact/lateral_friction")
        mu = _float(friction.get("value") if friction is not None else None, f"wheel link {child!r}: lateral_friction")
        wheel[side] = (radius, pos, velocity, effort, 1.0 if mu is None else mu)
    (rl, pl, vl, el, ml), (rr, pr, vr, er, mr) = wheel["left"], wheel["right"]
    if abs(rl - rr) > 1e-9 or abs(pl[0] - pr[0]) > 1e-9 or abs(pl[2] - pr[2]) > 1e-9:
        raise RobotModelError(f"the wheels {left.get('name')!r} and {right.get('name')!r} must be alike and on one axle "
                              "(same radius, same x and z)")
    if pl[1] - pr[1] <= 0:
        raise RobotModelError(f"the left wheel {left.get('name')!r} must lie at larger y than the right one")
    if abs(pl[2]) > 1e-6:
        raise RobotModelError(f"the base frame must sit on the wheel axle (the wheel joints at z = 0), got z = {pl[2]:g}")
    if (el is None) != (er is None):
        raise RobotModelError("give <limit effort> on both wheel joints or on neither")
    torque = min(el, er) if el is not None else mass * RATED_ACCELERATION * rl
    if torque <= 0:
        raise RobotModelError("the wheel joints' <limit effort> must be positive")

    sim = root.find("pybullet")
    cylinders = sim.get("cylinders", "hull") if sim is not None else "hull"
    if cylinders not in ("hull", "implicit"):
        raise RobotModelError(f'<pybullet cylinders> must be "hull" or "implicit", got {cylinders[:40]!r}')
    reach, lo, hi = _extent(links, frames)
    footprint = Footprint("disc", radius=reach)
    lx, ly = hi[0] - lo[0], hi[1] - lo[1]
    if lx * ly < math.pi * reach * reach:  # the rectangle is the tighter outline
        footprint = Footprint("rectangle", length=float(lx), width=float(ly), offset=(float(lo[0] + hi[0]) / 2, float(lo[1] + hi[1]) / 2))
    return RobotModel(
        wheel_radius=rl,
        track_width=float(pl[1] - pr[1]),
        footprint_radius=reach,
        axle_height=rl,
        urdf=path,
        footprint=footprint,
        mass=float(mass),
        max_wheel_speed=min(vl, vr),
        wheel_torque=torque,
        wheel_friction=min(ml, mr),
        left_joint=left.get("name"),
        right_joint=right.get("name"),
        implicit_cylinders=cylinders == "implicit",
    )


def _wheel_joints(joints: dict):
    """The two drive-wheel joints: the named pair, else the only two continuous joints."""
    continuous = [j for j in joints.values() if j.get("type") == "continuous"]
    named = (joints.get(LEFT_WHEEL_JOINT), joints.get(RIGHT_WHEEL_JOINT))
    if all(j is not None for j in named):
        for j in named:
            if j.get("type") != "continuous":
                raise RobotModelError(f"wheel joint {j.get('name')!r} must be continuous, it is {j.get('type')!r}")
        return named
    if len(continuous) != 2:
        found = ", ".join(repr(j.get("name")) for j in continuous) or "none"
        raise RobotModelError(f"needs two continuous wheel joints ({LEFT_WHEEL_JOINT!r} and {RIGHT_WHEEL_JOINT!r}, "
                              f"or exactly two continuous joints); found {len(continuous)}: {found}")
    a, b = continuous
    ya, yb = _floats(a.find("origin"), "xyz", (0, 0, 0), "")[1], _floats(b.find("origin"), "xyz", (0, 0, 0), "")[1]
    return (a, b) if ya > yb else (b, a)


def _link_frames(root: str, joints: dict, links: dict) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each link's frame in the root's: (rotation 3×3, position 3), through the joints' origins."""
    frames = {root: (np.eye(3), np.zeros(3))}
    by_parent: dict[str, list] = {}
    for j in joints.values():
        by_parent.setdefault(j.find("parent").get("link"), []).append(j)
    todo = [root]
    while todo:
        parent = todo.pop()
        rot, pos = frames[parent]
        for j in by_parent.get(parent, []):
            o = j.find("origin")
            xyz = np.array(_floats(o, "xyz", (0.0, 0.0, 0.0), f"joint {j.get('name')!r}: origin xyz"))
            rpy = _floats(o, "rpy", (0.0, 0.0, 0.0), f"joint {j.get('name')!r}: origin rpy")
            child = j.find("child").get("link")
            if child in frames:
                raise RobotModelError(f"link {child!r} is reached twice (the joints must form a tree)")
            frames[child] = (rot @ _rotation(rpy), pos + rot @ xyz)
            todo.append(child)
    missing = sorted(set(links) - set(frames))
    if missing:
        raise RobotModelError(f"links {missing} are not connected to the root")
    return frames


NANOMETRE = 9  # decimals of a metre the footprint's extent keeps


def _extent(links: dict, frames: dict) -> tuple[float, tuple[float, float], tuple[float, float]]:
    """The footprint of every collision shape seen from above: its reach from the base axis, and the
    corners (lo, hi) of the axis-aligned rectangle that holds it."""
    reach = 0.0
    lo, hi = [math.inf, math.inf], [-math.inf, -math.inf]

    def hold(points):
        for u, v in points:
            lo[0], lo[1], hi[0], hi[1] = min(lo[0], u), min(lo[1], v), max(hi[0], u), max(hi[1], v)

    for name, link in links.items():
        rot, pos = frames[name]
        ox, oy = pos[0], pos[1]
        for col in link.findall("collision"):
            where = f"link {name!r}: collision"
            origin = col.find("origin")
            cxyz = rot @ np.array(_floats(origin, "xyz", (0.0, 0.0, 0.0), f"{where} origin xyz"))
            crot = rot @ _rotation(_floats(origin, "rpy", (0.0, 0.0, 0.0), f"{where} origin rpy"))
            cx, cy = float(cxyz[0]), float(cxyz[1])
            geometry = col.find("geometry")
            if geometry is None or len(geometry) == 0:
                raise RobotModelError(f"{where} has no <geometry>")
            geom = geometry[0]
            if geom.tag == "cylinder":
                r = _positive(geom.get("radius"), f"{where} cylinder radius")
                half_len = _positive(geom.get("length"), f"{where} cylinder length") / 2
                corners = _cylinder_outline(r, half_len, crot[:, 2])
                reach = max(reach, max(math.hypot(ox + cx + u, oy + cy + v) for u, v in corners))
                hold((ox + cx + u, oy + cy + v) for u, v in corners)
                continue
            if geom.tag == "sphere":
                extent = _positive(geom.get("radius"), f"{where} sphere radius")
                hold([(ox + cx - extent, oy + cy - extent), (ox + cx + extent, oy + cy + extent)])
            elif geom.tag == "box":
                sx, sy, sz = _floats(geom, "size", None, f"{where} box size")
                if min(sx, sy, sz) <= 0:
                    raise RobotModelError(f"{where} box size must be positive")
                extent = math.hypot(sx, sy) / 2
                signs = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)], dtype=float)
                corners = (signs * (np.array([sx, sy, sz]) / 2)) @ crot.T
                hold((ox + cx + u, oy + cy + v) for u, v, _ in corners)
                if abs(crot[2, 2]) < 1 - 1e-9:  # tilted: the plan-view reach from its corners
                    reach = max(reach, max(math.hypot(ox + cx + u, oy + cy + v) for u, v, _ in corners))
                    continue
            else:
                raise RobotModelError(f"{where}: unsupported collision geometry <{geom.tag}> (box, cylinder and sphere only)")
            reach = max(reach, math.hypot(ox + cx, oy + cy) + extent)
    if not math.isfinite(lo[0]):
        raise RobotModelError("no collision shape: the footprint is unknown")
    # to the nanometre: sums of the URDF's decimals end in float noise (0.15 + 0.02 = 0.17000000000000004)
    return round(reach, NANOMETRE), (round(lo[0], NANOMETRE), round(lo[1], NANOMETRE)), (round(hi[0], NANOMETRE), round(hi[1], NANOMETRE))


def _float(text, where: str) -> float | None:
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        raise RobotModelError(f"{where} must be a number, got {text[:40]!r}") from None
    if not math.isfinite(value):
        raise RobotModelError(f"{where} must be finite, got {text[:40]!r}")
    return value


def _positive(text, where: str) -> float:
    value = _float(text, where)
    if value is None or value <= 0:
        raise RobotModelError(f"{where} must be a positive number")
    return value


def _floats(element, attr: str, default, where: str) -> tuple[float, float, float]:
    if element is None or element.get(attr) is None:
        if default is None:
            raise RobotModelError(f"{where} is missing")
        return tuple(float(v) for v in default)
    parts = element.get(attr).split()
    if len(parts) != 3:
        raise RobotModelError(f"{where} must be three numbers, got {element.get(attr)[:40]!r}")
    return tuple(_float(v, where) for v in parts)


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
