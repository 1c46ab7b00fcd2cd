import threading

import numpy as np

from guidance.servo import RateDivider, ServoLoop, StreamAges, TickStats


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


def test_rate_divider_keeps_the_stream_rate_when_servo_ticks_are_skipped():
    divider = RateDivider(0.004, 0.001)
    # a third of the servo ticks skipped, up to two in a row
    ticks = [k for k in range(4000) if k % 5 != 2 and k % 7 != 3]
    due = [k for k in ticks if divider.due(k * 0.001)]
    assert len(due) == 1000  # one message per 4 ms period, as without skips
    assert np.all(np.diff(due) <= 7)  # (every 4th tick that ran: 685 messages)


def test_rate_divider_restarts_after_a_stall_instead_of_bursting():
    divider = RateDivider(0.004, 0.001)
    ticks = [k for k in [*range(0, 8), *range(30, 40)] if divider.due(k * 0.001)]
    assert ticks == [0, 4, 30, 34, 38]


def test_rate_divider_at_a_rate_that_does_not_divide_the_servo_rate():
    divider = RateDivider(1.0 / 300.0, 0.001)
    assert sum(divider.due(k * 0.001) for k in range(3000)) == 900


def test_stream_ages_book_a_stall_that_ends_but_not_a_stream_that_stopped():
    ages = StreamAges(limit=0.1)
    for age in (0.001, 0.003):
        ages.seen(age)
    ages.arrived()
    for age in (0.001, 0.021, 0.041):  # a 40 ms stall, then the stream goes on
        ages.seen(age)
    ages.arrived()
    np.testing.assert_allclose(ages.stats.values(), [0.001, 0.003, 0.001, 0.021, 0.041])
    for age in np.arange(0.001, 0.2, 0.002):  # the device stopped: stale after 0.1 s
        ages.seen(age)
    ages.arrived()  # a new device's first pose
    assert ages.stats.count == 5
    assert ages.stats.summary()['max'] == 0.041


def test_tick_stats_since_a_count_and_past_the_ring():
    stats = TickStats(capacity=4)
    for k in range(3):
        stats.add(0.001 * k)
    mark = stats.count
    for k in range(3, 6):
        stats.add(0.001 * k)
    np.testing.assert_allclose(stats.since(mark), [0.003, 0.004, 0.005])
    np.testing.assert_allclose(stats.since(mark, mark + 2), [0.003, 0.004])
    np.testing.assert_allclose(stats.since(0), [0.002, 0.003, 0.004, 0.005])  # the ring's 4
    assert stats.since(stats.count).size == 0
