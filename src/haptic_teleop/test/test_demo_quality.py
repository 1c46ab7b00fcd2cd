from pathlib import Path

import numpy as np
import pytest

from haptic_teleop.bag_io import write_bag
from haptic_teleop.demo_import import demo_records
from haptic_teleop.demo_quality import max_gap_s, tracking_error
from haptic_teleop.handwriting import expert_trajectory
from haptic_teleop.workspace import WorkspaceMap, default_map


def test_tracking_error_and_gaps_of_a_synthetic_demo(tmp_path: Path) -> None:
    wmap = default_map()
    shifted = WorkspaceMap(wmap.scale, wmap.offset + [0.001, 0.0, 0.0], wmap.device_min,
                           wmap.device_max)
    device = expert_trajectory('3', 1, rate_hz=200)
    start = 1_800_000_000 * 10**9
    exact = demo_records(device, wmap, start)
    off = demo_records(device, shifted, start)
    records = [r for r in exact if r.topic.startswith('/omni')]
    records += [r for r in off if r.topic.startswith('/arm')]
    records.sort(key=lambda r: r.t_ns)
    bag = write_bag(tmp_path / 'shifted', records)
    result = tracking_error(bag, wmap)
    assert result['rms_m'] == pytest.approx(0.001, abs=1e-9)
    assert result['max_m'] == pytest.approx(0.001, abs=1e-9)
    assert result['samples'] == int(device.duration * 100) + 1
    assert max_gap_s(bag, '/arm/ee_pose') == pytest.approx(0.01, abs=1e-6)
    # a stall of the arm stream shows as a gap
    stalled = [r for r in records if not (r.topic == '/arm/ee_pose'
                                          and start + 10**9 < r.t_ns < start + 13 * 10**8)]
    bag = write_bag(tmp_path / 'stalled', stalled)
    assert max_gap_s(bag, '/arm/ee_pose') == pytest.approx(0.31, abs=0.011)
    assert max_gap_s(bag, '/arm/ee_pose', clock='receive') == pytest.approx(0.31, abs=0.011)
    assert np.isinf(max_gap_s(bag, '/none'))
