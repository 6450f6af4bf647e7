"""The sensor as a setting: the world file's [sensor] table, its overrides (RunConfig, --noise) and what the seed drives."""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap

import numpy as np
import pybullet as p
import pytest

from rna_bullet.cli import main
from rna_bullet.constants import MAX_RAYS, PHYSICS_HZ
from rna_bullet.episode import Episode, RunConfig, run
from rna_bullet.robot_model import RobotGeometry
from rna_bullet.sim.lidar import LidarConfig
from rna_bullet.world import SensorConfig, WorldError, dump_world, load_world, world_from_dict

BASE = """
size = [10.0, 8.0]
start = [1.25, 1.25]
goal = [8.75, 6.75]

[[box]]
center = [5.0, 4.0]
size = [1.0, 2.0]
height = 0.8
"""


def _write(tmp_path, sensor: str, name: str = "w.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(BASE) + "\n[sensor]\n" + textwrap.dedent(sensor))
    return path


def test_a_sensor_table_sets_every_field_and_round_trips(tmp_path):
    w = load_world(_write(tmp_path, "rays = 720\nrate = 20\nrange = 5.5\nheight = 0.3\nrange_sigma = 0.02\ndropout = 0.05\nfov = 270\n"))
    assert w.sensor == SensorConfig(rays=720, rate=20.0, range=5.5, height=0.3, range_sigma=0.02, dropout=0.05, fov=270.0)
    assert w.sensor.noisy
    path = tmp_path / "again.toml"
    path.write_text(dump_world(w))
    assert "[sensor]" in path.read_text()
    again = load_world(path)
    assert again.sensor == w.sensor


def test_without_a_sensor_table_the_defaults_hold_and_nothing_is_written():
    w = world_from_dict({"size": [10.0, 8.0], "start": [1.25, 1.25], "goal": [8.75, 6.75]})
    assert w.sensor == SensorConfig() and not w.sensor.noisy
    assert "[sensor]" not in dump_world(w)
    cfg = LidarConfig.for_world(w, RobotGeometry.from_urdf().footprint_radius)
    assert (cfg.n_rays, cfg.rate_hz, cfg.height, cfg.range_sigma, cfg.dropout) == (360, 10.0, 0.2, 0.0, 0.0)
    # the default range is the visual domain's reach: the far corner of the square VD
    assert cfg.max_range == pytest.approx((w.robot.visual_range + 0.5) * w.cell * math.sqrt(2.0))


def test_the_lidar_takes_the_world_sensor_and_casts_its_rays_at_its_height(tmp_path):
    from rna_bullet.sim.lidar import Lidar
    from rna_bullet.sim.physics import Simulation

    # a box 0.3 m tall in front of the robot: a lidar at 0.2 m sees it at its range, one at 0.5 m would not
    w = world_from_dict({
        "size": [10.0, 8.0], "start": [2.25, 4.25], "goal": [8.75, 4.25], "start_yaw": 0.0,
        "box": [{"center": [5.5, 4.25], "size": [1.0, 2.0], "height": 0.3}],
        "sensor": {"rays": 90, "range": 2.5, "height": 0.2},
    })
    sim = Simulation(w)
    try:
        sim.step()
        cfg = LidarConfig.for_world(w, sim.robot.geometry.footprint_radius)
        assert (cfg.n_rays, cfg.max_range, cfg.height) == (90, 2.5, 0.2)
        scan = Lidar(sim.client, sim.robot.body_id, cfg, np.random.default_rng(0)).scan(sim.robot.pose(), sim.t)
        assert scan.ranges.shape == (90,)
        assert not scan.hit[0]  # the box's face at x = 5.0 lies 2.75 m ahead: beyond the 2.5 m range
        near = LidarConfig.for_world(w, sim.robot.geometry.footprint_radius, max_range=3.0)
        scan = Lidar(sim.client, sim.robot.body_id, near, np.random.default_rng(0)).scan(sim.robot.pose(), sim.t)
        assert scan.hit[0] and scan.ranges[0] == pytest.approx(2.75, abs=1e-3)
    finally:
        sim.close()


BAD = [
    ("negative rays", "rays = -4", "sensor.rays: must be a positive whole number"),
    ("zero rays", "rays = 0", "sensor.rays: must be a positive whole number"),
    ("fractional rays", "rays = 360.5", "sensor.rays: must be a whole number"),
    ("rays as a boolean", "rays = true", "sensor.rays: must be a whole number"),
    ("more rays than PyBullet's batch", f"rays = {MAX_RAYS + 1}", f"MAX_RAY_INTERSECTION_BATCH_SIZE = {MAX_RAYS}"),
    ("rate not dividing 240 Hz", "rate = 7", "sensor.rate: must divide the physics rate of 240 Hz"),
    ("rate above 240 Hz", "rate = 480", "sensor.rate: must divide the physics rate"),
    ("negative rate", "rate = -10", "sensor.rate: must not be negative"),
    ("NaN rate", "rate = nan", "sensor.rate: must be a finite number"),
    ("negative range", "range = -3.0", "sensor.range: must not be negative"),
    ("range inside the footprint", "range = 0.1", "sensor.range: must exceed"),
    ("range beyond the field", "range = 13.0", "sensor.range: 13.0 m reaches beyond the field"),
    ("NaN range", "range = nan", "sensor.range: must be a finite number"),
    ("zero height", "height = 0.0", "sensor.height: must be positive"),
    ("height above a box", "height = 0.9", "sensor.height: 0.9 m is not below the top of box[0] (0.8 m)"),
    ("negative sigma", "range_sigma = -0.01", "sensor.range_sigma: must not be negative"),
    ("NaN sigma", "range_sigma = nan", "sensor.range_sigma: must be a finite number"),
    ("infinite sigma", "range_sigma = inf", "sensor.range_sigma: must be a finite number"),
    ("dropout of one", "dropout = 1.0", "sensor.dropout: must be a fraction in [0, 1)"),
    ("negative dropout", "dropout = -0.1", "sensor.dropout: must not be negative"),
    ("dropout as text", 'dropout = "some"', "sensor.dropout: must be a number"),
    ("unknown field", "beam_width = 0.5", "sensor.beam_width: unknown field"),
    ("zero field of view", "fov = 0", "sensor.fov: must be a sweep of more than 0 and at most 360 degrees"),
    ("field of view over a circle", "fov = 400", "sensor.fov: must be a sweep of more than 0 and at most 360 degrees"),
    ("negative field of view", "fov = -90", "sensor.fov: must not be negative"),
    ("NaN field of view", "fov = nan", "sensor.fov: must be a finite number"),
    ("field of view as text", 'fov = "270"', "sensor.fov: must be a number"),
]


@pytest.mark.parametrize("what,line,expected", BAD, ids=[b[0] for b in BAD])
def test_a_bad_sensor_value_is_refused_with_one_line_naming_file_and_field(tmp_path, what, line, expected):
    path = _write(tmp_path, line + "\n")
    with pytest.raises(WorldError) as info:
        load_world(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: ") and expected in message


def test_a_sensor_that_is_not_a_table_is_refused(tmp_path):
    path = tmp_path / "w.toml"
    path.write_text('sensor = 3\n' + textwrap.dedent(BASE))
    with pytest.raises(WorldError, match=r"sensor: must be a table"):
        load_world(path)


def test_the_batch_limit_is_pybullets_and_a_full_batch_is_accepted(tmp_path):
    assert MAX_RAYS == p.MAX_RAY_INTERSECTION_BATCH_SIZE
    assert load_world(_write(tmp_path, f"rays = {MAX_RAYS}\n")).sensor.rays == MAX_RAYS


def test_loading_and_checking_a_world_with_a_sensor_table_does_not_import_pybullet(tmp_path):
    # The [sensor] limits (physics rate, ray batch, wall height) come from rna_bullet.constants, so a
    # world file is checked without starting PyBullet: `rna-bullet check` and load_world stay light.
    good = _write(tmp_path, "rays = 720\nrate = 20\nrange = 5.5\nheight = 0.3\nrange_sigma = 0.02\ndropout = 0.05\n")
    bad = _write(tmp_path, "rays = 20000\n", name="bad.toml")
    code = textwrap.dedent(f"""
        import sys
        from rna_bullet.cli import main
        from rna_bullet.world import WorldError, load_world
        assert load_world({str(good)!r}).sensor.rays == 720
        try:
            load_world({str(bad)!r})
        except WorldError as exc:
            assert "sensor.rays" in str(exc)
        else:
            raise AssertionError("20000 rays were accepted")
        assert main(["check", {str(good)!r}]) == 0
        print(sorted(m for m in sys.modules if m.split(".")[0] == "pybullet" or m.startswith("rna_bullet.sim")))
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]"


def test_every_rate_that_divides_240_hz_is_accepted(tmp_path):
    rates = [PHYSICS_HZ / k for k in range(1, 49) if PHYSICS_HZ % k == 0]
    for rate in rates:
        assert load_world(_write(tmp_path, f"rate = {rate}\n")).sensor.rate == rate


# ----------------------------------------------------------------------------- into the run


def _small(sensor=None):
    d = {"size": [6.0, 6.0], "start": [1.25, 1.25], "goal": [4.75, 4.75], "time_limit": 4.0,
         "box": [{"center": [3.0, 2.5], "size": [0.5, 1.5]}]}
    if sensor:
        d["sensor"] = sensor
    return world_from_dict(d)


def test_run_config_fields_override_the_world_sensor_field_by_field():
    w = _small({"rays": 180, "rate": 20.0, "range_sigma": 0.03, "dropout": 0.1})
    assert RunConfig().sensor_for(w) == w.sensor
    s = RunConfig(range_sigma=0.01, lidar_rays=90).sensor_for(w)
    assert (s.rays, s.rate, s.range_sigma, s.dropout) == (90, 20.0, 0.01, 0.1)
    for bad, needle in (({"range_sigma": -1.0}, "range_sigma"), ({"dropout": 1.0}, "dropout"), ({"lidar_rate": 7.0}, "lidar_rate"),
                        ({"lidar_rays": MAX_RAYS + 1}, "lidar_rays"), ({"range_sigma": math.nan}, "range_sigma")):
        with pytest.raises(ValueError, match=needle):
            RunConfig(**bad)


def _episode(world, seed=0, config=None) -> Episode:
    """A physics episode, reset (its backend's lidar and its perception built), not yet run."""
    ep = Episode(world, "rna", config or RunConfig())
    ep.reset(seed)
    assert ep.status is None, ep.message
    return ep


def test_the_world_sensor_reaches_the_lidar_the_memory_and_the_tracker():
    w = _small({"rays": 180, "rate": 20.0, "range_sigma": 0.03, "dropout": 0.1})
    ep = _episode(w)
    try:
        cfg = ep.backend.lidar.config
        assert (cfg.n_rays, cfg.rate_hz, cfg.range_sigma, cfg.dropout) == (180, 20.0, 0.03, 0.1)
        assert ep.perception.memory.hit_nudge == pytest.approx(4 * 0.03)  # MemoryGrid.for_noise(σ)
        assert ep.perception.tracker.config.max_circle_rms == pytest.approx(0.025 + 1.5 * 0.03)  # TrackerConfig.for_noise(σ)
    finally:
        ep.close()
    ep = _episode(w, config=RunConfig(range_sigma=0.0, dropout=0.0))
    try:
        cfg = ep.backend.lidar.config
        assert (cfg.range_sigma, cfg.dropout, ep.perception.memory.hit_nudge) == (0.0, 0.0, 5e-3)
    finally:
        ep.close()


@pytest.mark.parametrize("rate", [10.0, 48.0, 120.0])
def test_the_loop_scans_at_the_sensor_rate_even_one_that_does_not_divide_the_control_rate(rate):
    w = _small({"rate": rate})
    ep = _episode(w, config=RunConfig(time_limit=2.0))
    times = []
    scan = ep.backend.lidar.scan

    def counting(pose, t):
        times.append(t)
        return scan(pose, t)

    ep.backend.lidar.scan = counting
    while ep.tick() is None:
        pass
    assert len(times) >= rate * 1.5
    assert np.allclose(np.diff(times), 1.0 / rate)


def _first_scan(world, seed, config=None):
    ep = _episode(world, seed, config)
    try:
        sim = ep.backend.sim
        sim.step()
        return ep.backend.lidar.scan(sim.robot.pose(), sim.t).ranges
    finally:
        ep.close()


def test_world_noise_and_the_same_noise_given_by_run_config_give_the_same_run():
    noisy = _small({"range_sigma": 0.02, "dropout": 0.05})
    by_world = run(noisy, seed=3)
    by_config = run(_small(), seed=3, config=RunConfig(range_sigma=0.02, dropout=0.05))
    assert by_world.trajectory == by_config.trajectory and by_world.decisions == by_config.decisions


def test_the_seed_drives_the_scans_of_a_noisy_sensor_and_nothing_without_noise():
    noisy, exact = _small({"range_sigma": 0.02, "dropout": 0.05}), _small()
    a, b = _first_scan(noisy, 3), _first_scan(noisy, 4)
    assert np.array_equal(a, _first_scan(noisy, 3), equal_nan=True)  # same seed, same scan
    assert not np.array_equal(a, b, equal_nan=True)
    assert np.isnan(a).sum() > 0 and not np.array_equal(np.isnan(a), np.isnan(b))  # the dropped rays differ too
    assert np.array_equal(_first_scan(exact, 3), _first_scan(exact, 4))
    assert run(exact, seed=3).trajectory == run(exact, seed=4).trajectory


# ----------------------------------------------------------------------------- the command line


def test_noise_on_the_command_line_is_checked_and_one_line(tmp_path, capsys):
    for text, needle in (("0.02,1.5", "dropout"), ("abc", "SIGMA[,DROPOUT]"), ("nan", "finite"), ("0.1,0.2,0.3", "SIGMA[,DROPOUT]"),
                         ("-0.1", "negative")):
        assert main(["run", "open_field", "--noise", text]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"error: --noise {text}:") and needle in err and err.count("\n") == 1, err
    assert main(["run", "open_field", "--mode", "grid", "--noise", "off"]) == 2
    assert "--noise needs --mode physics" in capsys.readouterr().err


def test_help_says_what_the_seed_drives(capsys):
    for cmd in ("run", "bench"):
        assert main([cmd, "--help"]) == 0
        out = " ".join(capsys.readouterr().out.split())
        assert "the seed drives the lidar's range noise and dropout" in out and "--noise SIGMA[,DROPOUT]" in out
