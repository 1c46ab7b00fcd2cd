"""PyBullet model of the 5-DoF writing arm, driven by Cartesian velocity commands (no rclpy).

Frames: every position and velocity is expressed in ``arm_base`` (REP-103, x forward, y
left, z up, origin at the arm base on the table top). The table top is z = 0 and the paper's
top surface is ``PAPER_TOP_Z`` = 0.001. The end effector is the URDF frame ``pen_tip``: its
origin is the ball point; its z axis runs along the pen from the tip towards the wrist, so
the pen is vertical (writing pose) when that axis is +z of ``arm_base``.

Resolved-rate control:

* task = tip linear velocity (3) + the pen tilt rate about the horizontal axis normal to the
  arm's vertical plane (1). The chain yaw-pitch-pitch-pitch-roll keeps the pen axis inside
  that plane, so of the two tilt components only this one is controllable; stacking both
  makes the 5x5 Jacobian rank 4 at every vertical-pen pose. The tilt rate is a P term that
  keeps the pen vertical. The remaining freedom (wrist roll, the pen spinning about its own
  axis) is held at its home angle by a posture term projected into the Jacobian's nullspace.
* resolved every 10 ms (the command tick), plus a joint-space hold term towards the integral
  of the resolved joint velocities (against the gravity sag of PyBullet's velocity motors);
  the velocity motors then run for ten 1 kHz physics substeps.
* damped least squares: ``qd = J^T (J J^T + lambda^2 I)^-1 xd`` with singular-value-adaptive
  damping (zero while the smallest singular value exceeds ``SINGULAR_THRESHOLD``, growing to
  ``dls_damping`` at a singularity), so the writing area is tracked exactly and stretched or
  folded poses stay bounded.
* joint velocities are scaled down together (direction kept) to 99 % of the URDF velocity
  limits, which PyBullet does not enforce, and stopped at the URDF position limits; the motors
  (VELOCITY_CONTROL) are limited to the URDF efforts.

Paper contact: the paper is a static rigid box and the pen's ball point a 1.5 mm sphere.
In addition the commanded tip velocity is clamped so the tip target never goes below the
paper top (a downward command on the paper only presses, it does not dig in), which keeps
penetration well below 1 mm. Contact is ``getClosestPoints`` between the pen and the paper
within ``contact_tolerance``; ink points are laid only in contact.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
import math
import os
from pathlib import Path
import xml.etree.ElementTree as ET

import numpy as np
import pybullet

#: Top surface of the paper sheet in arm_base (m); the table top is z = 0.
PAPER_TOP_Z = 0.001
#: Paper sheet (A5 landscape) centre and size in x, y (m); it covers the writing area.
PAPER_CENTER_XY = (0.30, 0.0)
PAPER_SIZE_XY = (0.210, 0.148)
#: Writing area on the paper: x range, y range (m).
WRITING_AREA = ((0.22, 0.38), (-0.06, 0.06))
#: Home: pen vertical, lifted 19 mm above the paper over the writing-area centre.
HOME_TIP = (0.30, 0.0, 0.02)
#: Fixed physics step (s) and the controller's default tick (s).
PHYSICS_DT = 0.001
TICK_DT = 0.01
#: Smallest Jacobian singular value below which damping starts (m/rad).
SINGULAR_THRESHOLD = 0.03
#: Ink points closer than this to the previous one in the same stroke are not stored (m).
INK_SPACING = 2.5e-4
#: Joint-space hold: every 10 ms the joints are steered back to the integral of the resolved
#: joint velocities with this gain (1/s), correcting the gravity sag of PyBullet's velocity
#: motors; the reference may lead the joints by at most HOLD_WINDOW (rad), so nothing winds
#: up at a limit.
HOLD_GAIN = 50.0
HOLD_WINDOW = 0.005
#: Joint velocities are commanded up to this fraction of the URDF limits: the constraint
#: solver overshoots a velocity target by up to ~0.05 %, the margin keeps the measured
#: joint velocities within the limits.
VELOCITY_MARGIN = 0.99
#: Upper bound of stored ink points (about 25 m of writing).
MAX_INK_POINTS = 100_000

JOINT_NAMES = ('base_yaw', 'shoulder_pitch', 'elbow_pitch', 'wrist_pitch', 'wrist_roll')
TIP_LINK = 'pen_tip'
PEN_LINK = 'pen'


def default_urdf_path() -> Path:
    """Path of the writing-arm URDF shipped as package data."""
    return Path(str(resources.files('arm_sim') / 'urdf' / 'writing_arm.urdf'))


@dataclass(frozen=True)
class ArmGeometry:
    """Kinematic constants and joint limits read from the URDF (m, rad, rad/s, N m)."""

    shoulder_height: float
    upper_arm: float
    forearm: float
    wrist_to_tip: float
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray

    @classmethod
    def from_urdf(cls, path: str | Path) -> ArmGeometry:
        """Parse joint origins and limits of the writing arm's URDF."""
        root = ET.parse(path).getroot()
        joints = {j.get('name'): j for j in root.iter('joint')}

        def origin_z(name: str) -> float:
            xyz = [float(v) for v in joints[name].find('origin').get('xyz').split()]
            return xyz[2]

        limits = [joints[name].find('limit') for name in JOINT_NAMES]
        return cls(
            shoulder_height=origin_z('base_yaw') + origin_z('shoulder_pitch'),
            upper_arm=origin_z('elbow_pitch'),
            forearm=origin_z('wrist_pitch'),
            wrist_to_tip=origin_z('wrist_roll') + origin_z('pen_tip_joint'),
            lower=np.array([float(lim.get('lower')) for lim in limits]),
            upper=np.array([float(lim.get('upper')) for lim in limits]),
            velocity=np.array([float(lim.get('velocity')) for lim in limits]),
            effort=np.array([float(lim.get('effort')) for lim in limits]),
        )

    def vertical_pen_ik(self, tip: Sequence[float], roll: float = 0.0) -> np.ndarray:
        """Joint angles (elbow up) that put the pen tip at ``tip`` with the pen vertical.

        Raises ValueError when the point is out of reach.
        """
        x, y, z = (float(v) for v in tip)
        yaw = math.atan2(y, x)
        reach = math.hypot(x, y)
        height = z + self.wrist_to_tip - self.shoulder_height
        a, b = self.upper_arm, self.forearm
        cos_elbow = (reach**2 + height**2 - a**2 - b**2) / (2.0 * a * b)
        if not -1.0 < cos_elbow < 1.0:
            raise ValueError(f'tip {tuple(tip)} is out of reach of the writing arm')
        elbow = math.acos(cos_elbow)
        shoulder = math.atan2(reach, height) - math.atan2(
            b * math.sin(elbow), a + b * math.cos(elbow)
        )
        wrist = math.pi - shoulder - elbow
        return np.array([yaw, shoulder, elbow, wrist, roll])


@dataclass(frozen=True)
class ArmState:
    """Arm status after a step (arm_base frame, SI units)."""

    time: float
    q: np.ndarray
    qd: np.ndarray
    effort: np.ndarray
    tip_position: np.ndarray
    tip_orientation: np.ndarray
    tip_linear_velocity: np.ndarray
    tip_angular_velocity: np.ndarray
    pen_axis: np.ndarray
    contact: bool


def scale_to_limits(qd: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """Scale a joint-velocity vector uniformly so no component exceeds its limit."""
    ratio = float(np.max(np.abs(qd) / limits))
    return qd / ratio if ratio > 1.0 else qd


def damped_pinv(jacobian: np.ndarray, damping: float, threshold: float) -> np.ndarray:
    """Damped least-squares inverse with singular-value-adaptive damping.

    lambda^2 = damping^2 * (1 - (s_min / threshold)^2) when s_min < threshold, else 0.
    """
    u, s, vt = np.linalg.svd(jacobian, full_matrices=False)
    s_min = float(s[-1])
    lam2 = damping**2 * (1.0 - (s_min / threshold) ** 2) if s_min < threshold else 0.0
    return (vt.T * (s / (s**2 + lam2 + 1e-12))) @ u.T


class _Client:
    """PyBullet functions bound to one physics client (cheaper than pybullet_utils')."""

    def __init__(self, client_id: int) -> None:
        self.client_id = client_id
        self.connected = True

    def __getattr__(self, name: str):
        function = getattr(pybullet, name)

        def bound(*args, **kwargs):
            return function(*args, physicsClientId=self.client_id, **kwargs)

        self.__dict__[name] = bound
        return bound


class WritingArmSim:
    """The writing arm on a table with a paper sheet, stepped in fixed 1 kHz substeps.

    ``step(v)`` drives the pen tip with the Cartesian linear velocity ``v`` (arm_base, m/s)
    for ``dt`` seconds. Real time is the caller's business (the node paces it).
    """

    def __init__(
        self,
        urdf_path: str | Path | None = None,
        gui: bool = False,
        max_speed: float = 0.25,
        dls_damping: float = 0.02,
        home: Sequence[float] | None = None,
        tilt_gain: float = 20.0,
        posture_gain: float = 5.0,
        contact_tolerance: float = 5e-4,
    ) -> None:
        if max_speed <= 0.0 or dls_damping < 0.0 or contact_tolerance < 0.0:
            raise ValueError('max_speed must be > 0, dls_damping and contact_tolerance >= 0')
        self.urdf_path = Path(urdf_path) if urdf_path is not None else default_urdf_path()
        self.geometry = ArmGeometry.from_urdf(self.urdf_path)
        self.max_speed = float(max_speed)
        self.dls_damping = float(dls_damping)
        self.tilt_gain = float(tilt_gain)
        self.posture_gain = float(posture_gain)
        self.contact_tolerance = float(contact_tolerance)
        self.home = self._checked_home(
            home if home is not None else self.geometry.vertical_pen_ik(HOME_TIP)
        )
        if gui and not os.environ.get('DISPLAY'):
            # PyBullet's GUI calls exit() when it cannot open a display: refuse first.
            raise RuntimeError('gui needs an X display, and DISPLAY is not set')
        client_id = pybullet.connect(pybullet.GUI if gui else pybullet.DIRECT)
        if client_id < 0:
            raise RuntimeError('cannot connect to a PyBullet physics server')
        self._client = _Client(client_id)
        self._build_scene()
        self._time = 0.0
        self._ink: list[np.ndarray] = []
        self._in_contact = False
        self.reset()

    # construction ------------------------------------------------------------------
    def _checked_home(self, home: Sequence[float]) -> np.ndarray:
        q = np.asarray(home, dtype=float)
        g = self.geometry
        if q.shape != (len(JOINT_NAMES),) or not np.all(np.isfinite(q)):
            raise ValueError(f'home needs {len(JOINT_NAMES)} finite joint angles, got {home}')
        if np.any(q < g.lower) or np.any(q > g.upper):
            raise ValueError(f'home {q.tolist()} is outside the joint limits')
        return q

    def _build_scene(self) -> None:
        c = self._client
        c.setGravity(0.0, 0.0, -9.81)
        c.setTimeStep(PHYSICS_DT)
        c.setPhysicsEngineParameter(numSolverIterations=50)
        table = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[0.40, 0.40, 0.02])
        table_vis = c.createVisualShape(
            pybullet.GEOM_BOX, halfExtents=[0.40, 0.40, 0.02], rgbaColor=[0.6, 0.45, 0.3, 1]
        )
        self.table_id = c.createMultiBody(0.0, table, table_vis, [0.25, 0.0, -0.02])
        half = [PAPER_SIZE_XY[0] / 2, PAPER_SIZE_XY[1] / 2, PAPER_TOP_Z / 2]
        paper = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        paper_vis = c.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=[1] * 4)
        self.paper_id = c.createMultiBody(
            0.0, paper, paper_vis, [PAPER_CENTER_XY[0], PAPER_CENTER_XY[1], PAPER_TOP_Z / 2]
        )
        c.changeDynamics(self.paper_id, -1, lateralFriction=0.2)
        self.arm_id = c.loadURDF(
            str(self.urdf_path), [0, 0, 0], useFixedBase=True,
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
        )
        links = {}
        joints = {}
        for index in range(c.getNumJoints(self.arm_id)):
            info = c.getJointInfo(self.arm_id, index)
            joints[info[1].decode()] = index
            links[info[12].decode()] = index
        self.joint_ids = [joints[name] for name in JOINT_NAMES]
        self.tip_link = links[TIP_LINK]
        self.pen_link = links[PEN_LINK]
        c.changeDynamics(self.arm_id, self.pen_link, lateralFriction=0.2)

    # commands ----------------------------------------------------------------------
    def reset(self, home: Sequence[float] | None = None) -> ArmState:
        """Teleport to ``home`` (default: the configured home), motors holding, ink cleared."""
        if home is not None:
            self.home = self._checked_home(home)
        for joint, angle in zip(self.joint_ids, self.home):
            self._client.resetJointState(self.arm_id, joint, float(angle), 0.0)
        self._q_ref = self.home.copy()
        self.halt()
        self._ink.clear()
        self._in_contact = self._touching()
        return self.state()

    def halt(self) -> None:
        """Stop now: zero joint velocity at full effort, hold reference = current pose."""
        self._q_ref, _ = self._joint_states()
        self._command_joints(np.zeros(len(JOINT_NAMES)))

    def step(self, cmd_linear_vel: Sequence[float], dt: float = TICK_DT) -> ArmState:
        """Drive the tip with linear velocity ``cmd_linear_vel`` (m/s) for ``dt`` seconds.

        ``dt`` is rounded to whole 1 ms substeps.
        The joint velocities are resolved every ``TICK_DT`` (10 ms of substeps).
        """
        v = np.asarray(cmd_linear_vel, dtype=float)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise ValueError(f'command must be 3 finite velocities, got {cmd_linear_vel!r}')
        g = self.geometry
        substeps = max(1, round(dt / PHYSICS_DT))
        per_solve = round(TICK_DT / PHYSICS_DT)
        for index in range(substeps):
            if index % per_solve == 0:
                horizon = min(substeps - index, per_solve) * PHYSICS_DT
                q, _ = self._joint_states()
                qd = self.joint_velocities(q, v, horizon)
                lag = np.clip(self._q_ref - q, -HOLD_WINDOW, HOLD_WINDOW)
                self._command_joints(self._limited(q, qd + HOLD_GAIN * lag, horizon))
                self._q_ref = np.clip(q + lag + qd * horizon, g.lower, g.upper)
            self._client.stepSimulation()
            self._time += PHYSICS_DT
            self._update_ink()
        return self.state()

    def joint_velocities(self, q: np.ndarray, v: np.ndarray, horizon: float) -> np.ndarray:
        """Joint velocities at ``q`` for tip velocity ``v`` held ``horizon`` seconds.

        The vertical velocity is limited so the tip does not go below the paper top within
        the horizon (pressing on the paper does not slow the stroke), then the speed is
        clamped to ``max_speed``; the result respects the velocity and position limits.
        """
        position, axis = self._tip_position_and_axis()
        v = v.copy()
        v[2] = max(v[2], (PAPER_TOP_Z - position[2]) / horizon)
        speed = float(np.linalg.norm(v))
        if speed > self.max_speed:
            v *= self.max_speed / speed
        jv, jw = self._jacobian(q)
        normal = np.array([-math.sin(q[0]), math.cos(q[0]), 0.0])
        # (axis x z_up) . normal: rotation rate that turns the pen axis back to vertical.
        tilt_rate = self.tilt_gain * (axis[1] * normal[0] - axis[0] * normal[1])
        jac = np.vstack([jv, normal @ jw])
        pinv = damped_pinv(jac, self.dls_damping, SINGULAR_THRESHOLD)
        qd = pinv @ np.append(v, tilt_rate)
        qd += (np.eye(len(q)) - pinv @ jac) @ (self.posture_gain * (self.home - q))
        return self._limited(q, qd, horizon)

    def _limited(self, q: np.ndarray, qd: np.ndarray, horizon: float) -> np.ndarray:
        """Scale ``qd`` to the velocity limits; stop at the position limits within horizon."""
        g = self.geometry
        qd = scale_to_limits(qd, VELOCITY_MARGIN * g.velocity)
        return np.clip(qd, (g.lower - q) / horizon, (g.upper - q) / horizon)

    # state -------------------------------------------------------------------------
    def state(self) -> ArmState:
        """Return the current joint and tip state (arm_base frame)."""
        q, qd = self._joint_states()
        effort = np.array(
            [s[3] for s in self._client.getJointStates(self.arm_id, self.joint_ids)]
        )
        link = self._client.getLinkState(
            self.arm_id, self.tip_link, computeLinkVelocity=1, computeForwardKinematics=1
        )
        orientation = np.array(link[5])
        return ArmState(
            time=self._time,
            q=q,
            qd=qd,
            effort=effort,
            tip_position=np.array(link[4]),
            tip_orientation=orientation,
            tip_linear_velocity=np.array(link[6]),
            tip_angular_velocity=np.array(link[7]),
            pen_axis=self._axis_of(orientation),
            contact=self._in_contact,
        )

    @property
    def time(self) -> float:
        """Simulated time since construction (s)."""
        return self._time

    @property
    def ink(self) -> np.ndarray:
        """Ink points laid on the paper, shape (N, 3), arm_base (z = paper top)."""
        return self.ink_since(0)

    @property
    def ink_count(self) -> int:
        """Number of ink points laid since the last reset."""
        return len(self._ink)

    def ink_since(self, first: int) -> np.ndarray:
        """Ink points from index ``first`` on, shape (N - first, 3) (cost of the new ones)."""
        return np.array(self._ink[first:]).reshape(-1, 3)

    def set_joint_positions(self, q: Sequence[float]) -> ArmState:
        """Teleport the joints to ``q`` (rad) at rest without touching the ink."""
        for joint, angle in zip(self.joint_ids, q):
            self._client.resetJointState(self.arm_id, joint, float(angle), 0.0)
        self._q_ref = np.asarray(q, dtype=float).copy()
        self.halt()
        self._in_contact = self._touching()
        return self.state()

    def close(self) -> None:
        """Disconnect from the physics server."""
        if self._client.connected:
            self._client.disconnect()
            self._client.connected = False

    def __enter__(self) -> WritingArmSim:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # internals ---------------------------------------------------------------------
    def _command_joints(self, qd: np.ndarray) -> None:
        self._client.setJointMotorControlArray(
            self.arm_id, self.joint_ids, pybullet.VELOCITY_CONTROL,
            targetVelocities=qd.tolist(), forces=self.geometry.effort.tolist(),
        )

    def _joint_states(self) -> tuple[np.ndarray, np.ndarray]:
        states = self._client.getJointStates(self.arm_id, self.joint_ids)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def _tip_position_and_axis(self) -> tuple[np.ndarray, np.ndarray]:
        link = self._client.getLinkState(self.arm_id, self.tip_link, computeForwardKinematics=1)
        return np.array(link[4]), self._axis_of(link[5])

    def _axis_of(self, quaternion: Sequence[float]) -> np.ndarray:
        matrix = np.array(self._client.getMatrixFromQuaternion(quaternion)).reshape(3, 3)
        return matrix[:, 2]

    def _jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        zeros = [0.0] * len(q)
        jv, jw = self._client.calculateJacobian(
            self.arm_id, self.tip_link, [0.0, 0.0, 0.0], q.tolist(), zeros, zeros
        )
        return np.array(jv), np.array(jw)

    def _touching(self) -> bool:
        points = self._client.getClosestPoints(
            self.arm_id, self.paper_id, self.contact_tolerance, linkIndexA=self.pen_link
        )
        return len(points) > 0

    def _update_ink(self) -> None:
        touching = self._touching()
        if touching and len(self._ink) < MAX_INK_POINTS:
            position, _ = self._tip_position_and_axis()
            point = np.array([position[0], position[1], PAPER_TOP_Z])
            new_stroke = not self._in_contact
            if new_stroke or not self._ink or np.linalg.norm(point - self._ink[-1]) >= INK_SPACING:
                self._ink.append(point)
        self._in_contact = touching
