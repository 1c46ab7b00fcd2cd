"""haptic_teleop.sched: the EEVDF slice of a node's threads (Linux 6.12+, no privilege)."""

import os
import subprocess
import sys
import threading

import pytest

from haptic_teleop import sched

#: A child process that sets the slices of its threads: one waiting thread to exclude, one
#: under SCHED_FIFO (needs CAP_SYS_NICE) to leave alone; prints each thread's slice.
CHILD = """
import os, threading
from haptic_teleop import sched
done = threading.Event()
def wait(): done.wait()
excluded = threading.Thread(target=wait); excluded.start()
realtime = threading.Thread(target=wait); realtime.start()
os.sched_setscheduler(realtime.native_id, os.SCHED_FIFO, os.sched_param(1))
count = sched.set_process_slices(300, exclude=[excluded.native_id])
late = threading.Thread(target=wait); late.start()  # created after: inherits the main's
print(count, *(sched.thread_slice_ns(t) for t in
               (threading.get_native_id(), excluded.native_id, late.native_id)),
      os.sched_getscheduler(realtime.native_id) == os.SCHED_FIFO)
done.set()
"""


def kernel_slice_ns() -> int:
    slice_ns = sched.thread_slice_ns(threading.get_native_id())
    if slice_ns is None:
        pytest.skip('this kernel does not show se.slice in /proc (EEVDF came in Linux 6.6)')
    return slice_ns


def test_the_slice_comes_from_the_environment_and_bad_values_are_refused() -> None:
    assert sched.slice_from_env({}) == sched.DEFAULT_SLICE_US == 100
    assert sched.slice_from_env({sched.SLICE_ENV: '0'}) == 0
    assert sched.slice_from_env({sched.SLICE_ENV: '2500'}) == 2500
    for bad in ('50', '100001', '-100', 'fast', ''):
        with pytest.raises(ValueError, match=sched.SLICE_ENV):
            sched.slice_from_env({sched.SLICE_ENV: bad})


def test_a_thread_gets_the_slice_it_asks_for_and_back_the_kernel_default() -> None:
    default = kernel_slice_ns()
    seen = []

    def ask() -> None:
        tid = threading.get_native_id()
        sched.set_thread_slice(tid, 250)
        seen.append(sched.thread_slice_ns(tid))
        sched.set_thread_slice(tid, 0)
        seen.append(sched.thread_slice_ns(tid))

    worker = threading.Thread(target=ask)
    worker.start()
    worker.join()
    assert seen == [250_000, default]
    assert sched.thread_slice_ns(threading.get_native_id()) == default  # ours untouched


def test_the_process_slices_skip_excluded_and_real_time_threads() -> None:
    default = kernel_slice_ns()
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except PermissionError:
        pytest.skip('SCHED_FIFO needs CAP_SYS_NICE')
    done = subprocess.run([sys.executable, '-c', CHILD], capture_output=True, text=True,
                          timeout=60, check=True)
    count, main, excluded, late, still_fifo = done.stdout.split()
    assert int(count) >= 1  # the main thread (and any the interpreter started)
    assert (int(main), int(excluded), int(late)) == (300_000, default, 300_000)
    assert still_fifo == 'True'


def test_a_thread_back_from_real_time_keeps_the_slice_it_asked_for() -> None:
    kernel_slice_ns()
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except PermissionError:
        pytest.skip('SCHED_FIFO needs CAP_SYS_NICE')
    seen = []

    def cycle() -> None:
        tid = threading.get_native_id()
        sched.set_thread_slice(tid, 200)
        os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(1))
        sched.restore_normal(tid)
        seen.extend([os.sched_getscheduler(tid), sched.thread_slice_ns(tid)])

    worker = threading.Thread(target=cycle)
    worker.start()
    worker.join()
    assert seen == [os.SCHED_OTHER, 200_000]
