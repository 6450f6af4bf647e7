"""Robot models ([robot] model): what is read from a URDF, the documented rules for the limits, the
one-line errors, and that every shipped robot drives and turns in physics as its model says."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

import rna_bullet
from rna_bullet.robot_model import MODELS, RATED_ACCELERATION, RobotModel, load_model
from rna_bullet.sim.physics import PHYSICS_HZ, Simulation
from rna_bullet.world import WorldError, dump_world, load_world, resolve_world_path, world_from_dict

DATA = Path(__file__).resolve().parent / "data"


def wheel(side: str, y: float, radius: float = 0.1, limit: str = '<limit velocity="5.0"/>', jtype: str = "continuous",
          axis: str = "0 1 0", mass: float = 0.5, name: str | None = None) -> str:
    name = name or f"{side}_wheel_joint"
    return f"""
  <link name="{side}_wheel"><inertial><mass value="{mass}"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <collision><origin rpy="1.5707963 0 0"/><geometry><cylinder radius="{radius}" length="0.03"/></geometry></collision></link>
  <joint name="{name}" type="{jtype}"><parent link="base_link"/><child link="{side}_wheel"/>
    <origin xyz="0 {y} 0"/><axis xyz="{axis}"/>{limit}</joint>"""


def urdf(body: str = '<box size="0.6 0.4 0.1"/>', body_xyz: str = "0 0 0.05", base_mass: float = 8.0, wheels: str | None = None,
         extra: str = "") -> str:
    wheels = wheel("left", 0.18) + wheel("right", -0.18) if wheels is None else wheels  # inside the body
    return f"""<?xml version="1.0"?>
<robot name="test">
  <link name="base_link"><inertial><mass value="{base_mass}"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
    <collision><origin xyz="{body_xyz}"/><geometry>{body}</geometry></collision></link>{wheels}{extra}
</robot>
"""


def write_world(tmp_path: Path, model: str, speed: float | None = None) -> Path:
    robot = f'model = "{model}"' + (f"\nspeed = {speed}" if speed is not None else "")
    path = tmp_path / "w.toml"
    path.write_text(f'size = [5.0, 5.0]\nstart = [1.0, 1.0]\ngoal = [4.0, 4.0]\n\n[robot]\n{robot}\n')
    return path


def world_error(tmp_path: Path, model: str, text: str | None, speed: float | None = None) -> str:
    if text is not None:
        (tmp_path / "robot.urdf").write_text(text)
    path = write_world(tmp_path, model, speed)
    with pytest.raises(WorldError) as info:
        load_world(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    return message


# --------------------------------------------------------------------------- the shipped robots


def test_the_jackal_is_the_size_the_issue_gives():
    m = load_model("jackal")
    fp = m.outline
    assert (fp.kind, fp.length, fp.width, fp.offset) == ("rectangle", pytest.approx(0.508), pytest.approx(0.430), (0.0, 0.0))
    assert m.wheel_radius == pytest.approx(0.098)
    assert m.track_width == pytest.approx(0.37)
    assert m.mass == pytest.approx(17.0, abs=0.5)
    assert m.max_speed == pytest.approx(2.0)
    assert m.inscribed_radius == pytest.approx(0.215)
    assert m.footprint_radius == pytest.approx(math.hypot(0.254, 0.215))  # the circumscribed radius


def test_the_disc_is_todays_robot():
    m = load_model("disc")
    assert m.outline.kind == "disc" and m.footprint_radius == pytest.approx(0.17)
    assert m.inscribed_radius == m.footprint_radius
    assert (m.wheel_radius, m.track_width, m.wheel_torque) == (pytest.approx(0.05), pytest.approx(0.26), 2.0)
    assert m.max_speed == pytest.approx(2.0)  # the world files' limit on robot.speed
    assert load_model() == RobotModel.from_urdf()  # the default model is the disc


# --------------------------------------------------------------------------- the rules, on a hand-made URDF


def test_limits_follow_the_documented_rules(tmp_path):
    (tmp_path / "r.urdf").write_text(urdf())
    m = load_model("r.urdf", tmp_path)
    mass = 8.0 + 2 * 0.5
    assert m.mass == pytest.approx(mass)
    assert (m.wheel_radius, m.track_width, m.max_wheel_speed) == (pytest.approx(0.1), pytest.approx(0.36), 5.0)
    assert m.max_speed == pytest.approx(0.5)  # ω_w · r
    assert m.max_yaw_rate == pytest.approx(2 * 0.5 / 0.36)  # 2·v_max / track
    assert m.wheel_torque == pytest.approx(mass * RATED_ACCELERATION * 0.1)  # no <limit effort>: sized from the mass
    assert m.max_acceleration == pytest.approx(min(RATED_ACCELERATION, 9.81 / 2))  # τ/(m·r), at most μ·g/2
    assert m.max_yaw_acceleration == pytest.approx(2 * m.max_acceleration / 0.36)
    assert m.stopping_distance(0.5) == pytest.approx(0.25 / (2 * m.max_acceleration))


def test_a_stated_effort_is_the_motor_torque(tmp_path):
    lim = '<limit effort="0.3" velocity="5.0"/>'
    (tmp_path / "r.urdf").write_text(urdf(wheels=wheel("left", 0.18, limit=lim) + wheel("right", -0.18, limit=lim)))
    m = load_model("r.urdf", tmp_path)
    assert m.wheel_torque == 0.3
    assert m.max_acceleration == pytest.approx(0.3 / (9.0 * 0.1))


@pytest.mark.parametrize("body,xyz,expected", [
    ('<box size="0.6 0.4 0.1"/>', "0 0 0.05", ("rectangle", 0.6, 0.4, (0.0, 0.0))),
    ('<box size="0.6 0.4 0.1"/>', "0.1 0 0.05", ("rectangle", 0.6, 0.4, (0.1, 0.0))),  # the body sits ahead of the axle
    ('<cylinder radius="0.3" length="0.1"/>', "0 0 0.05", ("disc", 0.3, None, None)),
])
def test_the_footprint_is_the_tighter_of_the_disc_and_the_rectangle_holding_every_shape(tmp_path, body, xyz, expected):
    (tmp_path / "r.urdf").write_text(urdf(body=body, body_xyz=xyz))
    fp = load_model("r.urdf", tmp_path).outline
    kind, a, b, offset = expected
    assert fp.kind == kind
    if kind == "rectangle":
        assert (fp.length, fp.width) == (pytest.approx(a), pytest.approx(b))
        assert fp.offset == pytest.approx(offset)
        ox = offset[0]
        assert fp.inscribed_radius == pytest.approx(min(a / 2 - abs(ox), b / 2))
        assert fp.circumscribed_radius == pytest.approx(math.hypot(a / 2 + abs(ox), b / 2))
    else:
        assert fp.radius == pytest.approx(a)


def test_four_continuous_joints_are_fine_when_the_two_driven_ones_are_named(tmp_path):
    wheels = (wheel("left", 0.2) + wheel("right", -0.2) + wheel("left_rear", 0.2, name="left_rear_joint")
              + wheel("right_rear", -0.2, name="right_rear_joint"))
    (tmp_path / "r.urdf").write_text(urdf(wheels=wheels))
    m = load_model("r.urdf", tmp_path)
    assert (m.left_joint, m.right_joint) == ("left_wheel_joint", "right_wheel_joint")


def test_two_unnamed_continuous_joints_are_the_wheels_left_at_larger_y(tmp_path):
    wheels = wheel("a", -0.2, name="a_joint") + wheel("b", 0.2, name="b_joint")
    (tmp_path / "r.urdf").write_text(urdf(wheels=wheels))
    m = load_model("r.urdf", tmp_path)
    assert (m.left_joint, m.right_joint) == ("b_joint", "a_joint")
    assert m.track_width == pytest.approx(0.4)


# --------------------------------------------------------------------------- world files


def test_a_urdf_path_is_taken_relative_to_the_world_file(tmp_path, monkeypatch):
    sub = tmp_path / "robots"
    sub.mkdir()
    (sub / "mine.urdf").write_text(urdf())
    path = write_world(tmp_path, "robots/mine.urdf", speed=0.4)
    monkeypatch.chdir(sub)  # not from the current folder
    w = load_world(path)
    assert Path(w.robot.model) == (sub / "mine.urdf").resolve()
    assert w.robot_model.max_speed == pytest.approx(0.5)
    again = world_from_dict(__import__("tomllib").loads(dump_world(w)), file=str(tmp_path / "elsewhere" / "copy.toml"))
    assert again.robot == w.robot  # written back as the absolute path: loads from anywhere


def test_shipped_models_are_named_and_the_default_is_the_disc(tmp_path):
    assert set(MODELS) == {"disc", "jackal"}
    assert load_world(write_world(tmp_path, "jackal", 2.0)).robot_model.outline.kind == "rectangle"
    plain = world_from_dict({"size": [5.0, 5.0], "start": [1.0, 1.0], "goal": [4.0, 4.0]})
    assert plain.robot.model == "disc" and "model" not in dump_world(plain)


@pytest.mark.parametrize("case,text,expected", [
    ("missing", None, "robot.model: no such URDF file"),
    ("not xml", "<robot><link name='a'>", "robot.model: URDF '{urdf}' is not XML"),
    ("not a robot", "<?xml version='1.0'?><sdf/>", "is <sdf>, not <robot>"),
    ("no masses", urdf().replace('<mass value="8.0"/>', ""), "link 'base_link' has no positive <inertial><mass value>"),
    ("one wheel", urdf(wheels=wheel("left", 0.2) + wheel("right", -0.2, jtype="fixed")), "wheel joint 'right_wheel_joint' must be continuous"),
    ("no wheels", urdf(wheels=wheel("a", 0.2, jtype="fixed", name="a")), "needs two continuous wheel joints"),
    ("three unnamed", urdf(wheels=wheel("a", 0.2, name="a") + wheel("b", -0.2, name="b") + wheel("c", 0.3, name="c")),
     "needs two continuous wheel joints"),
    ("no speed limit", urdf(wheels=wheel("left", 0.2, limit="") + wheel("right", -0.2, limit="")), "needs a positive <limit velocity=...>"),
    ("wrong axis", urdf(wheels=wheel("left", 0.2, axis="1 0 0") + wheel("right", -0.2, axis="1 0 0")), "must turn about the base's +y axis"),
    ("unlike wheels", urdf(wheels=wheel("left", 0.2) + wheel("right", -0.2, radius=0.12)), "must be alike and on one axle"),
    ("mesh", urdf(body='<mesh filename="body.stl"/>'), "unsupported collision geometry <mesh>"),
    ("bad number", urdf().replace('velocity="5.0"', 'velocity="fast"', 1), "must be a number, got 'fast'"),
])
def test_an_unusable_urdf_is_refused_in_one_line_naming_the_world_and_robot_model(tmp_path, case, text, expected):
    message = world_error(tmp_path, "robot.urdf", text)
    assert ": robot.model: " in message
    assert expected.format(urdf=tmp_path / "robot.urdf") in message


def test_a_cruise_speed_above_the_models_maximum_is_refused_on_robot_speed(tmp_path):
    message = world_error(tmp_path, "robot.urdf", urdf(), speed=0.6)
    assert ": robot.speed: 0.6 m/s exceeds the robot model's maximum of 0.5 m/s" in message
    assert load_world(write_world(tmp_path, "robot.urdf", 0.5)).robot.speed == 0.5


def test_a_model_that_is_not_a_string_is_refused(tmp_path):
    path = tmp_path / "w.toml"
    path.write_text('size = [5.0, 5.0]\nstart = [1.0, 1.0]\ngoal = [4.0, 4.0]\n[robot]\nmodel = 3\n')
    with pytest.raises(WorldError, match=r"robot\.model: must be \"disc\", \"jackal\" or the path of a URDF file, got 3"):
        load_world(path)


# --------------------------------------------------------------------------- physics: as the model says


def _drive(model: str, v: float, omega: float, seconds: float = 2.0):
    """Command (v, ω) from rest, raised at the model's acceleration limits (as its controller may), for
    ``seconds``; returns the distance driven, the yaw turned (unwrapped) and the kinematic prediction of both."""
    w = world_from_dict({"size": [30.0, 30.0], "start": [5.0, 15.0], "goal": [25.0, 15.0], "start_yaw": 0.0, "walls": False,
                         "robot": {"model": model}}, file="test")
    m = w.robot_model
    period = 4  # a command every 4 physics steps (60 Hz)
    with Simulation(w) as sim:
        sim.step(PHYSICS_HZ // 5)  # settle on the ground
        x0, y0, last = sim.robot.pose()
        cv = cw = turned = 0.0
        for _ in range(int(seconds * PHYSICS_HZ) // period):
            cv = min(v, cv + m.max_acceleration * period / PHYSICS_HZ)
            cw = min(omega, cw + m.max_yaw_acceleration * period / PHYSICS_HZ)
            sim.robot.drive(cv, cw)
            for _ in range(period):
                sim.step()
                yaw = sim.robot.pose()[2]
                turned += math.remainder(yaw - last, 2 * math.pi)
                last = yaw
        x1, y1, _ = sim.robot.pose()

    def trapezoid(target: float, acc: float) -> float:  # distance under a ramp at acc to target, then cruise
        ramp = target / acc
        return target * (seconds - ramp) + acc * ramp * ramp / 2

    return math.dist((x0, y0), (x1, y1)), turned, trapezoid(v, m.max_acceleration), trapezoid(omega, m.max_yaw_acceleration)


@pytest.mark.parametrize("model", sorted(MODELS))
@pytest.mark.parametrize("fraction", [0.5, 1.0])
def test_every_shipped_robot_drives_straight_as_its_model_says(model, fraction):
    v = fraction * load_model(model).max_speed
    dist, turned, expected, _ = _drive(model, v, 0.0)
    assert dist == pytest.approx(expected, rel=0.02)
    assert abs(turned) < math.radians(2.0)  # (the disc's faceted wheels veer 1.6° in the 3.6 m at 2 m/s; the Jackal's 0.2°)


@pytest.mark.parametrize("model", sorted(MODELS))
@pytest.mark.parametrize("fraction", [0.2, 1.0])
def test_every_shipped_robot_turns_in_place_as_its_model_says(model, fraction):
    omega = fraction * load_model(model).max_yaw_rate
    dist, turned, _, expected = _drive(model, 0.0, omega)
    assert turned == pytest.approx(expected, rel=0.05)
    assert dist < 0.06  # on the spot


def test_a_wheel_command_beyond_the_models_limit_keeps_its_curvature():
    w = world_from_dict({"size": [30.0, 30.0], "start": [15.0, 15.0], "goal": [25.0, 15.0], "walls": False,
                         "robot": {"model": "jackal"}}, file="test")
    with Simulation(w) as sim:
        m = sim.robot.geometry
        left, right = sim.robot.wheel_speeds_for(4.0, 4.0)  # twice the top speed, on a 1 m radius
        sim.robot.set_wheel_speeds(left, right)
        sim.step(3 * PHYSICS_HZ)
        v, omega = sim.robot.velocity()
    assert max(abs((v - omega * m.track_width / 2) / m.wheel_radius), abs((v + omega * m.track_width / 2) / m.wheel_radius)) \
        == pytest.approx(m.max_wheel_speed, rel=0.03)
    assert v / omega == pytest.approx(1.0, rel=0.03)


def test_a_simulation_refuses_a_robot_the_world_does_not_name():
    w = world_from_dict({"size": [5.0, 5.0], "start": [1.0, 1.0], "goal": [4.0, 4.0], "robot": {"model": "jackal"}}, file="test")
    with pytest.raises(ValueError, match="the world's robot is 'jackal'"):
        Simulation(w, load_model("disc"))


def test_the_disc_runs_a_shipped_world_exactly_as_before_robot_models():
    """The trajectory of crossing (rna, seed 0, physics) recorded on main at 756a88d, before the robot
    became a setting (first recorded on faa8e0b; main's issues 11-14 changed the run itself, and so did the
    tracker's early confirmation, re-recorded on issue-11r, and issue 26's prediction, re-recorded on issue-26,
    each with the robot model untouched): the disc's
    torque, joints and limits now come from its URDF, bit for bit the same."""
    recorded = json.loads((DATA / "disc_crossing_rna_seed0.json").read_text())
    result = rna_bullet.run(resolve_world_path("crossing"), planner="rna", seed=0, mode="physics")
    assert (result.status, result.sim_time) == (recorded["status"], recorded["sim_time"])
    assert [list(s) for s in result.trajectory] == recorded["trajectory"]
