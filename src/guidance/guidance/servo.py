"""Servo-loop scheduler: a callback at a fixed rate in a thread, on absolute deadlines.

Deadlines are ``t0 + k * period`` on the monotonic clock, so the loop never drifts. Each
tick sleeps until ``spin`` s before its deadline, then spins (yielding the GIL) to it, runs
the callback with the tick's deadline, and records the deviation ``start - deadline``.
With ``priority`` > 0 the thread asks for SCHED_FIFO real-time scheduling (as haptic device
drivers run their servo loops); if refused it runs normally and says why in
``priority_error``. A tick that starts a whole period late skips the missed deadlines
(counted in ``skipped``) instead of running them in a burst.
"""

from __future__ import annotations

from collections.abc import Callable
import os
import threading
import time

import numpy as np


class RateDivider:
    """Picks the ticks of a fast loop that start each period of a slower stream.

    ``due(deadline)`` is true for the tick nearest to (within half a tick of) or first after
    each multiple of ``period``, counted from the first tick, so a stream published from a
    1 kHz servo keeps its own rate when single servo ticks are skipped; publishing every
    ``period / tick_period``-th tick that ran would lose one message per that many skipped
    ticks. Only a stall longer than a whole period loses messages: the schedule then restarts
    at the late tick instead of bursting. A ``period`` shorter than the tick makes every tick
    due.
    """

    def __init__(self, period: float, tick_period: float) -> None:
        self.period = period
        self._tolerance = 0.5 * tick_period
        self._next: float | None = None

    def due(self, deadline: float) -> bool:
        """Whether the tick with this ``deadline`` (s) starts a period of the stream."""
        if self._next is None:
            self._next = deadline
        if deadline + self._tolerance < self._next:
            return False
        self._next += self.period
        if self._next <= deadline + self._tolerance:
            self._next = deadline + self.period
        return True


class TickStats:
    """Ring buffer of tick deviations (s) with summary statistics."""

    def __init__(self, capacity: int = 300_000) -> None:
        self._dev = np.zeros(int(capacity))
        self._count = 0
        self.skipped = 0
        self.max_abs = 0.0
        #: Count at each reader's previous :meth:`take`.
        self._taken: dict[str, int] = {}

    def add(self, deviation: float) -> None:
        """Record one tick's deviation from its deadline."""
        self._dev[self._count % len(self._dev)] = deviation
        self._count += 1
        self.max_abs = max(self.max_abs, abs(deviation))

    @property
    def count(self) -> int:
        """Number of ticks recorded since start (including overwritten ones)."""
        return self._count

    def values(self) -> np.ndarray:
        """Deviations still held in the ring (s)."""
        return self._dev[: min(self._count, len(self._dev))].copy()

    def summary(self, within: float = 0.0005) -> dict[str, float]:
        """Count, p50/p99/max of |deviation| (s) and the fraction within ``within`` s."""
        return _describe(self.values(), within, self._count, self.skipped)

    def since(self, start: int, end: int | None = None) -> np.ndarray:
        """Deviations recorded from the ``start``-th to the ``end``-th (default: the last).

        Only those the ring still holds: the newest ``capacity`` of them.
        """
        end = self._count if end is None else end
        fresh = max(0, min(end - start, len(self._dev)))
        return self._dev[np.arange(end - fresh, end) % len(self._dev)]

    def take(self, reader: str) -> np.ndarray:
        """Deviations recorded since ``reader``'s previous call (all held, at its first)."""
        count = self._count
        values = self.since(self._taken.get(reader, 0), count)
        self._taken[reader] = count
        return values

    def take_window(self, within: float = 0.0005) -> dict[str, float]:
        """Like :meth:`summary` for the ticks since the previous call (``ticks`` = their count)."""
        values = self.take('window')
        return _describe(values, within, values.size, None)


class StreamAges:
    """Ages (s) of a stream's newest sample, booked once a newer sample shows it went on.

    Call :meth:`seen` with the age at each use and :meth:`arrived` at each new sample. A stall
    that ends within ``limit`` s is booked whole. A wait that outlasts ``limit`` is not: the
    stream went stale, an outage rather than a delay, or it stopped (a device shut down), and
    its ages would only grow.
    """

    def __init__(self, limit: float, capacity: int = 60_000) -> None:
        self.limit = float(limit)
        self.stats = TickStats(capacity)
        self._waiting: list[float] = []

    def seen(self, age: float) -> None:
        """Note the stream's age at a use of its newest sample."""
        if age <= self.limit:
            self._waiting.append(age)
        else:
            self._waiting.clear()

    def arrived(self) -> None:
        """Book the ages noted since the sample before: a new one came."""
        for age in self._waiting:
            self.stats.add(age)
        self._waiting.clear()


def _describe(dev: np.ndarray, within: float, ticks: int, skipped: int | None) -> dict:
    dev = np.abs(dev)
    out = {'ticks': int(ticks), 'p50': 0.0, 'p99': 0.0, 'max': 0.0, 'within': 0.0,
           'within_count': 0}
    if skipped is not None:
        out['skipped'] = int(skipped)
    if dev.size:
        out.update(p50=float(np.percentile(dev, 50)), p99=float(np.percentile(dev, 99)),
                   max=float(dev.max()), within=float(np.mean(dev <= within)),
                   within_count=int(np.sum(dev <= within)))
    return out


class ServoLoop:
    """Run ``callback(deadline_s)`` at ``rate_hz`` in a daemon thread (see module doc)."""

    def __init__(
        self,
        rate_hz: float,
        callback: Callable[[float], None],
        spin: float = 0.0,
        capacity: int = 300_000,
        priority: int = 0,
    ) -> None:
        if not (rate_hz > 0.0 and spin >= 0.0 and 0 <= priority <= 99):
            raise ValueError(f'rate_hz > 0, spin >= 0 and priority in 0..99 required, got '
                             f'{rate_hz}, {spin}, {priority}')
        self.priority = int(priority)
        self.priority_error = ''
        self.period_ns = int(round(1e9 / rate_hz))
        self.callback = callback
        self.spin_ns = int(spin * 1e9)
        self.stats = TickStats(capacity)
        self.errors = 0
        self.last_error: str = ''
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def running(self) -> bool:
        """Whether the loop thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    def start(self) -> None:
        """Start the loop thread (no-op if running)."""
        if self.running:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name='servo', daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 1.0) -> None:
        """Ask the loop to stop and wait for it."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)

    def _set_priority(self) -> None:
        """Give this thread SCHED_FIFO ``priority`` (Linux; needs CAP_SYS_NICE)."""
        if self.priority <= 0:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
        except (AttributeError, OSError) as error:
            self.priority_error = f'SCHED_FIFO {self.priority} refused: {error}'

    def _run(self) -> None:
        self._set_priority()
        period = self.period_ns
        deadline = time.monotonic_ns() + period
        while not self._stop.is_set():
            remaining = deadline - time.monotonic_ns()
            if remaining > self.spin_ns:
                time.sleep((remaining - self.spin_ns) * 1e-9)
            while time.monotonic_ns() < deadline:
                time.sleep(0)
            start = time.monotonic_ns()
            late = start - deadline
            self.stats.add(late * 1e-9)
            try:
                self.callback(deadline * 1e-9)
            except Exception as error:  # a bad tick must not kill the servo thread
                self.errors += 1
                self.last_error = f'{type(error).__name__}: {error}'
            deadline += period
            now = time.monotonic_ns()
            if now - deadline >= period:
                missed = (now - deadline) // period
                self.stats.skipped += int(missed)
                deadline += missed * period
