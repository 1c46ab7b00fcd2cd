"""haptic_teleop.sched: the EEVDF slice of a node's threads (Linux 6.12+, no privilege)."""

import os
import subprocess
import sys
import threading

import pytest

from haptic_teleop import graph, sched

#: A child process that sets the slices of its threads: one waiting thread to exclude and, with
#: argument 1, one under SCHED_FIFO (needs CAP_SYS_NICE) to leave alone; prints each slice.
CHILD = """
import os, sys, threading
from haptic_teleop import sched
done = threading.Event()
def wait(): done.wait()
excluded = threading.Thread(target=wait); excluded.start()
realtime = threading.Thread(target=wait); realtime.start()
if sys.argv[1] == '1':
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
        pytest.skip('this kernel does not show se.slice in /proc (6.14 and later do)')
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


def rt_permitted() -> None:
    if not graph.rt_permitted(1):
        pytest.skip('SCHED_FIFO needs CAP_SYS_NICE')


def run_child(realtime: bool) -> list[str]:
    return subprocess.run([sys.executable, '-c', CHILD, str(int(realtime))],
                          capture_output=True, text=True, timeout=60, check=True).stdout.split()


def test_the_process_slices_skip_excluded_threads_and_new_threads_inherit() -> None:
    default = kernel_slice_ns()
    count, main, excluded, late, fifo = run_child(realtime=False)
    assert int(count) >= 2  # the main thread and the other waiting one at least
    assert (int(main), int(excluded), int(late), fifo) == (300_000, default, 300_000, 'False')


def test_the_process_slices_leave_real_time_threads_alone() -> None:
    kernel_slice_ns()
    rt_permitted()
    count, main, _, _, fifo = run_child(realtime=True)
    assert int(main) == 300_000 and fifo == 'True'
    assert int(count) == int(run_child(realtime=False)[0]) - 1


def test_a_thread_back_from_real_time_gets_its_slice_back() -> None:
    """graph.set_process_priority(pid, 0) relies on it: the kernel keeps a custom slice."""
    kernel_slice_ns()
    rt_permitted()
    seen = []

    def cycle() -> None:
        tid = threading.get_native_id()
        sched.set_thread_slice(tid, 200)
        os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(1))
        os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
        seen.extend([os.sched_getscheduler(tid), sched.thread_slice_ns(tid)])

    worker = threading.Thread(target=cycle)
    worker.start()
    worker.join()
    assert seen == [os.SCHED_OTHER, 200_000]
