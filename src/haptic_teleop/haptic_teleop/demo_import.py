"""Import trajectories recorded elsewhere (CSV or .npy: t, x, y[, z]) as demonstration bags.

The result has the topics of a demo recorded through the graph: /omni/pose, /omni/twist,
/omni/pen_down (device frame), /arm/ee_pose, /arm/ee_twist, /arm/pen_contact (arm_base
frame), resampled to 100 Hz, velocities by finite differences. /arm/joint_states and
/arm/cmd_vel are not produced (no arm ran). Input in the robot frame is mapped back to the
device with the exact inverse workspace map. Without z the pen is down throughout.
Everything is parsed and checked before anything is written, and the bag is written
atomically, so bad input leaves nothing behind.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path
import sys
import time

import numpy as np

from haptic_teleop.bag_io import TYPESTORE, BagError, Record, serialize, write_bag
from haptic_teleop.handwriting import PEN_DOWN_Z
from haptic_teleop.trajectory import Trajectory
from haptic_teleop.workspace import WorkspaceMap, default_map

POSE, TWIST, BOOL = ('geometry_msgs/msg/PoseStamped', 'geometry_msgs/msg/TwistStamped',
                     'std_msgs/msg/Bool')
UNITS = {'m': 1.0, 'mm': 1e-3}


class DemoImportError(ValueError):
    """Input that cannot become a demo, with the reason (file, row, column)."""


def _table_from_csv(path: Path) -> np.ndarray:
    try:
        rows = [row for row in csv.reader(path.read_text().splitlines()) if any(row)]
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise DemoImportError(f'{path}: cannot read CSV: {error}') from error
    if not rows:
        raise DemoImportError(f'{path}: empty file')
    columns = [c.strip().lower() for c in rows[0]]
    first_numeric = True
    try:
        [float(c) for c in columns]
    except ValueError:
        first_numeric = False
    if first_numeric:
        names, body, first_line = ['t', 'x', 'y', 'z'][:len(columns)], rows, 1
    else:
        names, body, first_line = columns, rows[1:], 2
    missing = [c for c in ('t', 'x', 'y') if c not in names]
    if missing:
        raise DemoImportError(f'{path}: header {columns} lacks column(s) {missing}')
    wanted = [names.index(c) for c in ('t', 'x', 'y', 'z') if c in names]
    values = []
    for line, row in enumerate(body, start=first_line):
        if len(row) != len(names):
            raise DemoImportError(
                f'{path}:{line}: expected {len(names)} values, got {len(row)}')
        try:
            values.append([float(row[k]) for k in wanted])
        except ValueError as error:
            raise DemoImportError(f'{path}:{line}: not a number ({error})') from error
    return np.asarray(values, dtype=float).reshape(-1, len(wanted))


def load_table(path: str | Path) -> np.ndarray:
    """Read an (N, 3 or 4) array of t, x, y[, z] from a CSV (header optional) or .npy file."""
    path = Path(path)
    if not path.is_file():
        raise DemoImportError(f'{path}: no such file')
    if path.suffix.lower() == '.npy':
        try:
            table = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as error:
            raise DemoImportError(f'{path}: not a numeric .npy array: {error}') from error
    else:
        table = _table_from_csv(path)
    table = np.asarray(table)
    if table.dtype.kind not in 'fiu' or table.ndim != 2 or table.shape[1] not in (3, 4):
        raise DemoImportError(
            f'{path}: need a numeric N x 3 or N x 4 table (t, x, y[, z]), got {table.shape}')
    return table.astype(float)


def table_to_device(table: np.ndarray, frame: str, wmap: WorkspaceMap,
                    units: str = 'm') -> Trajectory:
    """Device-frame trajectory of a t, x, y[, z] table given in ``frame`` (device or robot)."""
    if len(table) < 2:
        raise DemoImportError(f'need at least 2 samples, got {len(table)}')
    if not np.all(np.isfinite(table)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(table), axis=1))[0])
        raise DemoImportError(f'sample {bad} holds NaN or inf')
    t = table[:, 0] - table[0, 0]
    if np.any(np.diff(t) <= 0.0):
        bad = int(np.flatnonzero(np.diff(t) <= 0.0)[0]) + 1
        raise DemoImportError(f'time must increase strictly (sample {bad})')
    xyz = np.zeros((len(table), 3))
    xyz[:, :table.shape[1] - 1] = table[:, 1:] * UNITS[units]
    if frame == 'robot':
        if table.shape[1] == 3:
            xyz[:, 2] = wmap.to_robot(np.zeros(3))[2]  # on the paper
        xyz = wmap.to_device(xyz)
    outside = ~wmap.in_device_box(xyz, tol=1e-9)
    if np.any(outside):
        bad = int(np.flatnonzero(outside)[0])
        raise DemoImportError(
            f'sample {bad} at {np.round(xyz[bad], 4).tolist()} m (device frame) lies outside '
            f'the device box {wmap.device_min.tolist()} .. {wmap.device_max.tolist()}; '
            'check --frame and --units')
    return Trajectory(t, xyz, pen=xyz[:, 2] <= PEN_DOWN_Z)


def _header(stamp_ns: int, frame: str) -> object:
    std = TYPESTORE.types
    stamp = std['builtin_interfaces/msg/Time'](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    return std['std_msgs/msg/Header'](stamp=stamp, frame_id=frame)


def _vector_msgs(stamp_ns: int, frame: str, pos: np.ndarray, vel: np.ndarray):
    types = TYPESTORE.types
    point = types['geometry_msgs/msg/Point'](x=pos[0], y=pos[1], z=pos[2])
    quat = types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)
    pose = types[POSE](header=_header(stamp_ns, frame),
                       pose=types['geometry_msgs/msg/Pose'](position=point, orientation=quat))
    vector = types['geometry_msgs/msg/Vector3']
    twist = types[TWIST](header=_header(stamp_ns, frame), twist=types['geometry_msgs/msg/Twist'](
        linear=vector(x=vel[0], y=vel[1], z=vel[2]), angular=vector(x=0.0, y=0.0, z=0.0)))
    return serialize(pose, POSE), serialize(twist, TWIST)


def demo_records(device: Trajectory, wmap: WorkspaceMap, start_ns: int,
                 rate_hz: float = 100.0) -> list[Record]:
    """Bag records of a demo: device and arm pose, twist and pen state at ``rate_hz``."""
    traj = Trajectory(device.t, device.pos, pen=device.pen).resample(rate_hz)
    traj = traj.with_finite_velocity()
    robot_pos = wmap.to_robot(traj.pos)
    robot_vel = wmap.velocity_to_robot(traj.vel)
    pen_type = TYPESTORE.types[BOOL]
    records = []
    for k in range(len(traj)):
        stamp = start_ns + int(round((traj.t[k] - traj.t[0]) * 1e9))
        omni_pose, omni_twist = _vector_msgs(stamp, 'omni', traj.pos[k], traj.vel[k])
        arm_pose, arm_twist = _vector_msgs(stamp, 'arm_base', robot_pos[k], robot_vel[k])
        pen = serialize(pen_type(data=bool(traj.pen[k])), BOOL)
        records += [Record('/omni/pose', POSE, stamp, omni_pose),
                    Record('/omni/twist', TWIST, stamp, omni_twist),
                    Record('/omni/pen_down', BOOL, stamp, pen),
                    Record('/arm/ee_pose', POSE, stamp, arm_pose),
                    Record('/arm/ee_twist', TWIST, stamp, arm_twist),
                    Record('/arm/pen_contact', BOOL, stamp, pen)]
    return records


def import_demo(source: str | Path, out: str | Path, frame: str = 'device', units: str = 'm',
                wmap: WorkspaceMap | None = None, start_ns: int | None = None) -> Path:
    """Convert ``source`` into the bag ``out`` (which must not exist); return its path."""
    out = Path(out)
    if out.exists():
        raise BagError(f'{out} exists already; refusing to overwrite a bag')
    if frame not in ('device', 'robot') or units not in UNITS:
        raise DemoImportError('frame must be device or robot, units m or mm')
    wmap = wmap or default_map()
    try:
        device = table_to_device(load_table(source), frame, wmap, units)
    except DemoImportError as error:
        message = str(error)
        prefix = '' if message.startswith(str(source)) else f'{source}: '
        raise DemoImportError(prefix + message) from None
    stamp = time.time_ns() if start_ns is None else int(start_ns)
    return write_bag(out, demo_records(device, wmap, stamp))


def main(argv: list[str] | None = None) -> int:
    """Console script ``demo_import``."""
    parser = argparse.ArgumentParser(prog='demo_import', description=__doc__.split('\n')[0])
    parser.add_argument('source', help='CSV (columns t,x,y[,z], header optional) or .npy')
    parser.add_argument('--out', required=True, help='bag directory to create')
    parser.add_argument('--frame', choices=['device', 'robot'], default='device',
                        help='coordinates of the input (omni or arm_base frame)')
    parser.add_argument('--units', choices=sorted(UNITS), default='m')
    parser.add_argument('--workspace', help='workspace map YAML (default: the shipped one)')
    parser.add_argument('--start-ns', type=int, help='stamp of the first sample (default now)')
    args = parser.parse_args(argv)
    try:
        wmap = WorkspaceMap.from_yaml(args.workspace) if args.workspace else None
        path = import_demo(args.source, args.out, args.frame, args.units, wmap, args.start_ns)
    except (ValueError, BagError, OSError) as error:
        print(f'demo_import: error: {error}', file=sys.stderr)
        return 2
    print(f'wrote {path}')
    return 0
