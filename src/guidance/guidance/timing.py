"""Adaptive timing of the guidance centre: it waits, within a bound, for a hand that lags.

The paper's field is indexed by time: its centre is where the skill is *now*. A novice whose
own plan runs late is then pulled along the path as well as across it, and against a
compliant grip the Omni's 3.3 N go into the tug of war over timing; the stylus is left
millimetres off the path. Path-following guidance in rehabilitation robotics lets the
patient's timing vary inside a moving window (Duschau-Wicke et al., IEEE TNSRE 2010, "path
control"); :class:`AdaptiveTiming` does that for a streamed skill.

The centre is rendered at a time ``s`` on the setpoint clock that advances at the rate

    ds/dt = max(0, 1 + gain * tau),    tau = (x - c(s)) . c_dot(s) / |c_dot(s)|^2

where ``tau`` (clipped to +-:data:`MAX_TIMING_ERROR`) is how many seconds the stylus ``x``
leads the centre along the path. ``s`` never passes the stream's time ``t`` (the skill's
future is not known yet) and never trails it by more than ``max_lag``: a hand that stops is
pulled along again. Where the path is slower than ``min_speed``, ``tau`` says nothing and the
centre keeps time. ``gain`` or ``max_lag`` 0: ``s = t``, the paper's field.
"""

from __future__ import annotations

from collections.abc import Callable
import math

import numpy as np

#: Largest timing error (s) one tick may act on: a stylus far off the path is not "early".
MAX_TIMING_ERROR = 0.1

CentreFn = Callable[[float], tuple[np.ndarray, np.ndarray]]


class AdaptiveTiming:
    """Time of the guidance centre that waits up to ``max_lag`` s for a lagging stylus."""

    def __init__(self, gain: float = 0.0, max_lag: float = 0.0,
                 min_speed: float = 0.005) -> None:
        if not (0.0 <= gain < math.inf and 0.0 <= max_lag < math.inf
                and 0.0 < min_speed < math.inf):
            raise ValueError(f'gain and max_lag must be >= 0 and min_speed > 0, got {gain}, '
                             f'{max_lag}, {min_speed}')
        self.gain = float(gain)
        self.max_lag = float(max_lag)
        self.min_speed = float(min_speed)
        self._time: float | None = None
        self._stream_time = 0.0
        self.lag = 0.0

    @property
    def enabled(self) -> bool:
        """Whether the centre's timing adapts at all."""
        return self.gain > 0.0 and self.max_lag > 0.0

    def reset(self) -> None:
        """Forget the phase (a new run of the skill): the next centre keeps the stream's time."""
        self._time = None
        self.lag = 0.0

    def advance(self, t: float, pos: np.ndarray, centre: CentreFn) -> float:
        """Advance to stream time ``t`` with the stylus at ``pos``; the time to render at.

        ``centre(s)`` returns the centre's position and velocity at setpoint time ``s``. The
        phase moves by the stream time passed since the last call (a late tick loses none).
        """
        if not self.enabled or not math.isfinite(t):
            return t
        dt, self._stream_time = t - self._stream_time, t
        if self._time is None:
            self._time = t
        else:
            c, c_dot = centre(self._time)
            speed2 = float(c_dot @ c_dot)
            rate = 1.0
            if speed2 > self.min_speed * self.min_speed:
                lead = float((np.asarray(pos, dtype=float) - c) @ c_dot) / speed2
                lead = min(max(lead, -MAX_TIMING_ERROR), MAX_TIMING_ERROR)
                rate = max(0.0, 1.0 + self.gain * lead)
            self._time = min(max(self._time + rate * max(dt, 0.0), t - self.max_lag), t)
        self.lag = t - self._time
        return self._time
