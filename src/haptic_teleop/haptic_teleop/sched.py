"""Latency hint for a node's threads under normal scheduling: a short EEVDF slice.

Linux schedules normal (SCHED_OTHER) threads with EEVDF since 6.6, and since 6.12 a thread may
ask for a shorter time slice than the default (``sched_attr.sched_runtime``, 0.1-100 ms, no
privilege needed). A thread with a shorter slice gets an earlier virtual deadline when it
wakes and preempts a thread with a longer one, so a 100 Hz tick that sleeps most of the time
runs when its timer fires instead of after the slice of whatever holds the core. It does not
raise the thread's share of the CPU, as a real-time policy or a lower nice value would. Older
kernels accept the request and ignore it. Threads under a real-time policy are left alone;
one returned to SCHED_OTHER gets its slice back from the kernel.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
import ctypes
import errno
import os
import struct

#: Environment variable: the slice (microseconds) of the nodes' threads; 0 keeps the kernel's.
SLICE_ENV = 'HAPTIC_SLICE_US'
#: Default slice (us): the kernel's shortest. Measured by scripts/bench_loop.py.
DEFAULT_SLICE_US = 100
#: sched_setattr(2) on x86_64 and aarch64.
_SYSCALL = {'x86_64': 314, 'aarch64': 274}.get(os.uname().machine)
#: struct sched_attr, SCHED_ATTR_SIZE_VER0: size, policy, flags, nice, priority, runtime,
#: deadline, period.
_ATTR = struct.Struct('IIQiIQQQ')
_LIBC = ctypes.CDLL(None, use_errno=True)
_LIBC.syscall.restype = ctypes.c_long


def slice_from_env(environ: Mapping[str, str] | None = None) -> int:
    """Return the requested slice (us) from :data:`SLICE_ENV`; ValueError names a bad value."""
    text = (os.environ if environ is None else environ).get(SLICE_ENV, str(DEFAULT_SLICE_US))
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value != 0 and not 100 <= value <= 100_000:
        raise ValueError(f'{SLICE_ENV}={text!r}: expected 0 (the kernel default) or 100-100000 us')
    return value


def set_thread_slice(tid: int, slice_us: int) -> None:
    """Give normal-scheduled thread ``tid`` a slice of ``slice_us`` (0: the kernel default).

    Keeps its nice value. Raises OSError when the kernel refuses (ProcessLookupError when the
    thread is gone).
    """
    if _SYSCALL is None:
        raise OSError(errno.ENOSYS, f'sched_setattr: no syscall number for {os.uname().machine}')
    nice = os.getpriority(os.PRIO_PROCESS, tid)
    attr = ctypes.create_string_buffer(
        _ATTR.pack(_ATTR.size, os.SCHED_OTHER, 0, nice, 0, slice_us * 1000, 0, 0))
    if _LIBC.syscall(_SYSCALL, ctypes.c_long(tid), attr, ctypes.c_uint(0)) != 0:
        code = ctypes.get_errno()
        raise OSError(code, f'sched_setattr: {os.strerror(code)}')


def thread_slice_ns(tid: int) -> int | None:
    """Return this process's thread's slice (ns) from /proc; None where it is not shown.

    /proc shows it for normal-scheduled threads on recent kernels (6.14 and some 6.12 builds).
    """
    try:
        with open(f'/proc/self/task/{tid}/sched') as stats:
            for line in stats:
                if line.startswith('se.slice'):
                    return int(line.split(':')[1])
    except (OSError, ValueError):
        pass
    return None


def set_process_slices(slice_us: int, exclude: Iterable[int] = ()) -> int:
    """Set the slice of every normal-scheduled thread of this process but ``exclude``.

    Threads created later inherit their creator's. Returns the number of threads set.
    """
    skip = set(exclude)
    count = 0
    for name in os.listdir('/proc/self/task'):
        tid = int(name)
        if tid in skip:
            continue
        try:
            if os.sched_getscheduler(tid) != os.SCHED_OTHER:
                continue
            set_thread_slice(tid, slice_us)
        except ProcessLookupError:
            continue  # the thread ended meanwhile
        count += 1
    return count
