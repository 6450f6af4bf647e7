"""The differential-drive robot in PyBullet: the model's URDF, its wheels by joint name, its motors, its pose."""

from __future__ import annotations

import math

import pybullet as p

from ..robot_model import DEFAULT_URDF, RobotModel

#: m/s² the shipped disc (its 2 N·m motors, plain pure pursuit) speeds up at from standstill (measured: 0 → 0.5 m/s
#: in 0.1 s; tested): the planners' prediction for a controller without an acceleration limit of its own.
ACCELERATION = 5.0


class DiffDrive:
    """One robot body in one physics client; all commands pass that client's id."""

    def __init__(self, client: int, position: tuple[float, float], yaw: float, geometry: RobotModel | None = None):
        self.client = client
        self.geometry = geometry or RobotModel.from_urdf(DEFAULT_URDF)
        self.body_id = p.loadURDF(
            str(self.geometry.urdf),
            basePosition=(position[0], position[1], self.geometry.axle_height),
            baseOrientation=p.getQuaternionFromEuler((0.0, 0.0, yaw)),
            flags=p.URDF_USE_INERTIA_FROM_FILE | (p.URDF_USE_IMPLICIT_CYLINDER if self.geometry.implicit_cylinders else 0),
            physicsClientId=client,
        )
        joints = {}
        for k in range(p.getNumJoints(self.body_id, physicsClientId=client)):
            info = p.getJointInfo(self.body_id, k, physicsClientId=client)
            joints[info[1].decode()] = k
        self.left_joint = joints[self.geometry.left_joint]
        self.right_joint = joints[self.geometry.right_joint]
        self.set_wheel_speeds(0.0, 0.0)

    def set_wheel_speeds(self, left: float, right: float) -> None:
        """Wheel angular velocities in rad/s, applied as velocity-controlled motors of the model's torque.

        A command beyond the model's maximum wheel speed is scaled down, both wheels alike, so the
        curvature stays the one asked for.
        """
        fastest = max(abs(left), abs(right))
        limit = self.geometry.max_wheel_speed
        if fastest > limit:
            left, right = left * limit / fastest, right * limit / fastest
        for joint, w in ((self.left_joint, left), (self.right_joint, right)):
            p.setJointMotorControl2(
                self.body_id, joint, p.VELOCITY_CONTROL, targetVelocity=w, force=self.geometry.wheel_torque, physicsClientId=self.client
            )

    def wheel_speeds_for(self, v: float, omega: float) -> tuple[float, float]:
        """Unicycle (v m/s, ω rad/s) → (left, right) wheel rad/s from the URDF's geometry."""
        r, b = self.geometry.wheel_radius, self.geometry.track_width
        return ((v - omega * b / 2) / r, (v + omega * b / 2) / r)

    def drive(self, v: float, omega: float) -> None:
        self.set_wheel_speeds(*self.wheel_speeds_for(v, omega))

    def pose(self) -> tuple[float, float, float]:
        """(x, y, yaw in radians) of the base."""
        pos, orn = p.getBasePositionAndOrientation(self.body_id, physicsClientId=self.client)
        yaw = p.getEulerFromQuaternion(orn)[2]
        return (pos[0], pos[1], yaw)

    def velocity(self) -> tuple[float, float]:
        """(forward speed m/s, yaw rate rad/s) of the base."""
        lin, ang = p.getBaseVelocity(self.body_id, physicsClientId=self.client)
        _, _, yaw = self.pose()
        return (lin[0] * math.cos(yaw) + lin[1] * math.sin(yaw), ang[2])
