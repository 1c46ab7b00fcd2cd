"""Latency hint for a node's threads under normal scheduling: a short EEVDF slice.

Linux 6.12 and later schedule normal (SCHED_OTHER) threads with EEVDF, where a thread may ask
for a shorter time slice than the default (``sched_attr.sched_runtime``, 0.1-100 ms, no
privilege needed). A thread with a shorter slice gets an earlier virtual deadline when it
wakes and preempts a thread with a longer one, so a 100 Hz tick that sleeps most of the time
runs when its timer fires instead of after the slice of whatever holds the core. It does not
raise the thread's share of the CPU, as a real-time policy or a lower nice value would. Older
kernels accept the request and ignore it. Threads under a real-time policy are left alone.
"""

from __future__ import annotations

from collections.abc import Iterable
import ctypes
import os
import struct

#: Environment variable: the slice (microseconds) of the nodes' threads; 0 keeps the kernel's.
SLICE_ENV = 'HAPTIC_SLICE_US'
#: Default slice (us): the kernel's shortest. Measured by scripts/bench_loop.py.
DEFAULT_SLICE_US = 100
#: sched_setattr(2): x86_64 and aarch64 syscall numbers.
_SYSCALLS = {'x86_64': 314, 'aarch64': 274}
#: struct sched_attr, SCHED_ATTR_SIZE_VER0: size, policy, flags, nice, priority, runtime,
#: deadline, period.
_ATTR = struct.Struct('IIQiIQQQ')


def slice_from_env(environ: dict[str, str] | None = None) -> int:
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

    Keeps its nice value. Raises OSError when the kernel refuses (or has no sched_setattr).
    """
    number = _SYSCALLS.get(os.uname().machine)
    if number is None:
        raise OSError(f'sched_setattr: unknown syscall number on {os.uname().machine}')
    nice = os.getpriority(os.PRIO_PROCESS, tid)
    attr = ctypes.create_string_buffer(
        _ATTR.pack(_ATTR.size, os.SCHED_OTHER, 0, nice, 0, slice_us * 1000, 0, 0))
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.syscall(number, tid, attr, 0) != 0:
        errno = ctypes.get_errno()
        raise OSError(errno, f'sched_setattr: {os.strerror(errno)}')


def thread_slice_ns(tid: int, pid: int | str = 'self') -> int | None:
    """Return the thread's slice (ns) from /proc, or None where the kernel does not show it."""
    try:
        with open(f'/proc/{pid}/task/{tid}/sched') as stats:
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


def restore_normal(tid: int, pid: int | str = 'self') -> None:
    """Return thread ``tid`` of ``pid`` to normal scheduling with the slice it had asked for.

    A real-time policy keeps the thread's slice; setting SCHED_OTHER alone would reset it.
    """
    slice_ns = thread_slice_ns(tid, pid)
    if slice_ns is None:
        os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
    else:
        set_thread_slice(tid, min(max(slice_ns // 1000, 100), 100_000))
