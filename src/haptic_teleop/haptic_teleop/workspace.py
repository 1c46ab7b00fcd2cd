"""Linear per-axis map between the haptic device workspace and the robot's writing area.

``robot = scale * device + offset`` (omni frame to arm_base frame, no rotation). The inverse is
exact, velocities map with the scale alone, and the device box bounds what the map accepts.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import sys

import numpy as np
import yaml

_CONFIG_NAME = 'workspace.yaml'


def _vector(value: object, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float).reshape(-1)
    if array.shape != (3,):
        raise ValueError(f'{name} must have 3 components, got {array.shape[0]}')
    if not np.all(np.isfinite(array)):
        raise ValueError(f'{name} must be finite, got {array.tolist()}')
    return array


@dataclass(frozen=True)
class WorkspaceMap:
    """Per-axis scale and offset from the device box (omni frame) to the robot (arm_base)."""

    scale: np.ndarray
    offset: np.ndarray
    device_min: np.ndarray
    device_max: np.ndarray

    def __post_init__(self) -> None:
        scale = _vector(self.scale, 'scale')
        if np.any(np.abs(scale) < 1e-9):
            raise ValueError(f'scale components must be non-zero, got {scale.tolist()}')
        low = _vector(self.device_min, 'device_min')
        high = _vector(self.device_max, 'device_max')
        if np.any(high <= low):
            raise ValueError(f'device box is empty: min {low.tolist()} max {high.tolist()}')
        object.__setattr__(self, 'scale', scale)
        object.__setattr__(self, 'offset', _vector(self.offset, 'offset'))
        object.__setattr__(self, 'device_min', low)
        object.__setattr__(self, 'device_max', high)

    # positions ---------------------------------------------------------------------------
    def to_robot(self, device_pos: np.ndarray) -> np.ndarray:
        """Robot position(s) (..., 3) of device position(s) (..., 3)."""
        return np.asarray(device_pos, dtype=float) * self.scale + self.offset

    def to_device(self, robot_pos: np.ndarray) -> np.ndarray:
        """Device position(s) of robot position(s): the exact inverse of :meth:`to_robot`."""
        return (np.asarray(robot_pos, dtype=float) - self.offset) / self.scale

    # velocities (and any other free vectors) ---------------------------------------------
    def velocity_to_robot(self, device_vel: np.ndarray) -> np.ndarray:
        """Robot velocity of a device velocity (the offset does not act on vectors)."""
        return np.asarray(device_vel, dtype=float) * self.scale

    def velocity_to_device(self, robot_vel: np.ndarray) -> np.ndarray:
        """Device velocity of a robot velocity (inverse of :meth:`velocity_to_robot`)."""
        return np.asarray(robot_vel, dtype=float) / self.scale

    # boxes -------------------------------------------------------------------------------
    @property
    def robot_min(self) -> np.ndarray:
        """Lower corner of the device box mapped into the robot frame."""
        return np.minimum(self.to_robot(self.device_min), self.to_robot(self.device_max))

    @property
    def robot_max(self) -> np.ndarray:
        """Upper corner of the device box mapped into the robot frame."""
        return np.maximum(self.to_robot(self.device_min), self.to_robot(self.device_max))

    def in_device_box(self, device_pos: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Whether device position(s) lie inside the box grown by ``tol`` (bool per point)."""
        pos = np.asarray(device_pos, dtype=float)
        inside = (pos >= self.device_min - tol) & (pos <= self.device_max + tol)
        return np.all(inside, axis=-1)

    def clamp_device(self, device_pos: np.ndarray) -> np.ndarray:
        """Device position(s) clamped into the device box."""
        return np.clip(np.asarray(device_pos, dtype=float), self.device_min, self.device_max)

    def clamp_robot(self, robot_pos: np.ndarray) -> np.ndarray:
        """Robot position(s) clamped into the image of the device box."""
        return np.clip(np.asarray(robot_pos, dtype=float), self.robot_min, self.robot_max)

    def validate_device(self, device_pos: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Return finite positions inside the box, else raise ValueError saying which."""
        pos = np.asarray(device_pos, dtype=float)
        if not np.all(np.isfinite(pos)):
            raise ValueError('device position contains NaN or inf')
        outside = ~np.atleast_1d(self.in_device_box(pos, tol))
        if np.any(outside):
            worst = np.atleast_2d(pos)[np.argmax(outside)]
            raise ValueError(
                f'device position {np.round(worst, 4).tolist()} m is outside the box '
                f'{self.device_min.tolist()} .. {self.device_max.tolist()}'
            )
        return pos

    # construction ------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict) -> WorkspaceMap:
        """Build from the ``workspace_map`` mapping of the YAML file."""
        if not isinstance(data, dict):
            raise ValueError('workspace map config must be a mapping')
        section = data.get('workspace_map', data)
        missing = [k for k in ('scale', 'offset', 'device_min', 'device_max') if k not in section]
        if missing:
            raise ValueError(f'workspace map config lacks {missing}')
        return cls(section['scale'], section['offset'], section['device_min'],
                   section['device_max'])

    @classmethod
    def from_yaml(cls, path: str | os.PathLike) -> WorkspaceMap:
        """Read a workspace map YAML file (see config/workspace.yaml)."""
        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as error:
            raise ValueError(f'cannot read workspace map {path}: {error}') from error
        return cls.from_dict(data)

    def to_dict(self) -> dict:
        """Return the map as the YAML ``workspace_map`` mapping."""
        return {'workspace_map': {
            'scale': self.scale.tolist(), 'offset': self.offset.tolist(),
            'device_min': self.device_min.tolist(), 'device_max': self.device_max.tolist(),
        }}


def teleop_command(wmap: WorkspaceMap, device_pos: np.ndarray, device_vel: np.ndarray,
                   ee_pos: np.ndarray | None, kp: float, lead_s: float,
                   max_speed: float) -> np.ndarray:
    """Arm velocity command: mapped feed-forward plus proportional correction, clamped."""
    target = wmap.to_robot(wmap.clamp_device(device_pos + lead_s * device_vel))
    command = wmap.velocity_to_robot(device_vel)
    if ee_pos is not None:
        command = command + kp * (target - ee_pos)
    speed = float(np.linalg.norm(command))
    return command * (max_speed / speed) if speed > max_speed else command


def default_config_path() -> Path:
    """Location of the shipped workspace.yaml (source tree, colcon install or venv share)."""
    here = Path(__file__).resolve()
    candidates = [here.parents[1] / 'config' / _CONFIG_NAME]
    candidates += [
        Path(prefix) / 'share' / 'haptic_teleop' / 'config' / _CONFIG_NAME
        for prefix in [*os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep),
                       str(here.parents[4]) if len(here.parents) > 4 else '', sys.prefix]
        if prefix
    ]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f'{_CONFIG_NAME} not found in {[str(c) for c in candidates]}')


def default_map() -> WorkspaceMap:
    """Load the project's workspace map from the shipped config (works without ament)."""
    return WorkspaceMap.from_yaml(default_config_path())
