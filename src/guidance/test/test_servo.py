import threading

import numpy as np

from guidance.servo import ServoLoop, TickStats


def test_deadlines_are_absolute_and_evenly_spaced():
    deadlines = []
    done = threading.Event()

    def tick(deadline):
        deadlines.append(deadline)
        if len(deadlines) >= 200:
            done.set()

    loop = ServoLoop(1000.0, tick)
    loop.start()
    assert done.wait(20.0)
    loop.stop()
    assert not loop.running
    steps = np.round(np.diff(deadlines) * 1000.0, 6)  # periods, in ms, from the schedule
    assert set(np.unique(steps)) <= set(range(1, 1000))  # whole periods only: no drift
    assert loop.stats.count >= 200
    assert loop.errors == 0


def test_callback_errors_are_counted_not_fatal():
    calls = []
    done = threading.Event()

    def tick(deadline):
        calls.append(deadline)
        if len(calls) >= 20:
            done.set()
        raise RuntimeError('bad tick')

    loop = ServoLoop(500.0, tick)
    loop.start()
    assert done.wait(20.0)
    loop.stop()
    assert loop.errors >= 20
    assert 'bad tick' in loop.last_error


def test_tick_stats_summary():
    stats = TickStats(capacity=4)
    for dev in (0.0001, -0.0002, 0.0003, 0.002, 0.0001):
        stats.add(dev)
    summary = stats.summary(within=0.0005)
    assert summary['ticks'] == 5
    assert summary['max'] == 0.002
    assert summary['within'] == 0.75  # the ring holds the last 4 values
    assert len(stats.values()) == 4


def test_tick_stats_windows():
    stats = TickStats(capacity=10)
    for dev in (0.0001, 0.0009):
        stats.add(dev)
    first = stats.take_window()
    assert first['ticks'] == 2 and first['within_count'] == 1
    for dev in (0.0002, 0.0003, 0.0004):
        stats.add(dev)
    second = stats.take_window()
    assert second['ticks'] == 3 and second['within'] == 1.0
    assert second['max'] == 0.0004
    assert stats.take_window()['ticks'] == 0
