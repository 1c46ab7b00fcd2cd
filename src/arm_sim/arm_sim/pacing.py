"""Real-time pacing of the simulation against a monotonic wall clock (no rclpy)."""

from __future__ import annotations


class RealTimePacer:
    """Decide how much simulated time each timer tick must advance to keep up with the wall.

    The first tick advances one ``period``; later ticks advance the wall time elapsed since
    the first tick minus the simulated time already run, in whole ``quantum`` steps (the
    physics step, at least one), so timer jitter averages out.
    When the simulation falls more than ``max_catch_up`` behind (a stall), the lost time
    is dropped (counted in ``dropped_s``) and the tick advances one period.
    """

    def __init__(self, period: float, quantum: float, max_catch_up: float = 0.1) -> None:
        if not 0.0 < quantum <= period <= max_catch_up:
            raise ValueError('need 0 < quantum <= period <= max_catch_up')
        self.period = float(period)
        self.quantum = float(quantum)
        self.max_catch_up = float(max_catch_up)
        self.dropped_s = 0.0
        self.stalls = 0
        self._wall_start: float | None = None
        self._simulated = 0.0

    def advance(self, wall_now: float) -> float:
        """Return the seconds of simulation this tick must run (and account for them)."""
        if self._wall_start is None:
            self._wall_start = wall_now - self.period
        lag = (wall_now - self._wall_start) - self._simulated
        if lag > self.max_catch_up:
            self.stalls += 1
            self.dropped_s += lag - self.period
            self._wall_start += lag - self.period
            lag = self.period
        step = max(1, round(lag / self.quantum)) * self.quantum
        self._simulated += step
        return step
