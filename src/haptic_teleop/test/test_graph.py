"""Graph process handling: killed runners, real-time node processes, server restarts."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from haptic_teleop.graph import (
    CpuLedger,
    Graph,
    GraphError,
    GraphTimeout,
    StartLog,
    cpu_seconds,
    node_preexec,
    rt_permitted,
    set_process_priority,
)

RUNNER = textwrap.dedent("""
    import subprocess, sys, time
    from haptic_teleop.graph import die_with_parent
    child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'],
                             preexec_fn=die_with_parent)
    print(child.pid, flush=True)
    time.sleep(60)
""")


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f'/proc/{pid}/stat') as stat:  # a zombie has exited
        return stat.read().rsplit(')', 1)[1].split()[0] != 'Z'


def test_children_die_when_the_runner_is_killed() -> None:
    runner = subprocess.Popen([sys.executable, '-c', RUNNER], stdout=subprocess.PIPE, text=True)
    child = int(runner.stdout.readline())
    assert alive(child)
    runner.send_signal(signal.SIGKILL)
    runner.wait(5)
    deadline = time.monotonic() + 5.0
    while alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not alive(child)


POLICIES = textwrap.dedent("""
    import os, threading
    policies = [os.sched_getscheduler(0)]
    worker = threading.Thread(target=lambda: policies.append(os.sched_getscheduler(0)))
    worker.start()
    worker.join()
    print(*policies, os.sched_getparam(0).sched_priority)
""")


@pytest.mark.parametrize('priority', [0, 7])
def test_a_real_time_node_process_and_its_threads_run_under_sched_fifo(priority: int) -> None:
    if priority and not rt_permitted():
        pytest.skip('SCHED_FIFO needs CAP_SYS_NICE')
    done = subprocess.run([sys.executable, '-c', POLICIES], capture_output=True, text=True,
                          preexec_fn=node_preexec(priority), check=True)
    policy = os.SCHED_FIFO if priority else os.SCHED_OTHER
    assert done.stdout.split() == [str(policy), str(policy), str(priority)]


THREADED = textwrap.dedent("""
    import sys, threading
    for _ in range(2):
        threading.Thread(target=sys.stdin.read, daemon=True).start()
    print('ready', flush=True)
    sys.stdin.read()
""")


def test_a_running_process_moves_to_sched_fifo_and_back_with_all_its_threads() -> None:
    if not rt_permitted(9):
        pytest.skip('SCHED_FIFO needs CAP_SYS_NICE')
    child = subprocess.Popen([sys.executable, '-c', THREADED], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline() == 'ready\n'
        tasks = [int(t) for t in os.listdir(f'/proc/{child.pid}/task')]
        assert len(tasks) >= 3
        set_process_priority(child.pid, 9)
        assert {(os.sched_getscheduler(t), os.sched_getparam(t).sched_priority)
                for t in tasks} == {(os.SCHED_FIFO, 9)}
        set_process_priority(child.pid, 0)
        assert {(os.sched_getscheduler(t), os.sched_getparam(t).sched_priority)
                for t in tasks} == {(os.SCHED_OTHER, 0)}
    finally:
        child.kill()
        child.wait()


def test_only_the_servers_own_restart_makes_its_clients_settle_again() -> None:
    starts = StartLog()
    starts.record('skill_learner_node', 10.0)
    starts.record('omni_device_node', 20.0)
    assert starts.server_of('/skill_learner/start') == 10.0
    assert starts.server_of('/omni_device/start') == 20.0
    assert starts.server_of('omni_device/set_parameters') == 20.0
    # A service of a node this graph did not start: any start may have been its server's.
    assert starts.server_of('/elsewhere/go') == 20.0
    starts.record('skill_learner_node', 30.0)
    assert starts.server_of('/skill_learner/start') == 30.0


@pytest.mark.ros
def test_the_client_keeps_spinning_while_other_threads_destroy_its_subscriptions(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from std_msgs.msg import Int32

    from haptic_teleop.graph import ClientNode, claim_domain

    domain, lock = claim_domain()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    client = ClientNode('test_graph_client')
    # Two busy processes load the cores, as the nodes of a run do: the race needs the spin
    # thread preempted while it builds its wait set.
    busy = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(2)]
    try:
        node = client.node
        publisher = node.create_publisher(Int32, '/graph_test/stream', 10)
        publishing = node.create_timer(0.001, lambda: publisher.publish(Int32(data=1)))
        for k in range(100):  # a long wait set widens the window
            node.create_subscription(Int32, f'/graph_test/idle_{k}', lambda msg: None, 1)
        for _ in range(2000):  # as Experiment's wait_device_poses does, against a 1 kHz stream
            sub = node.create_subscription(Int32, '/graph_test/stream', lambda msg: None, 10)
            time.sleep(0.0002)
            node.destroy_subscription(sub)
        for process in busy:
            process.kill()
        received = []
        node.create_subscription(Int32, '/graph_test/stream', received.append, 10)
        deadline = time.monotonic() + 10.0
        while len(received) < 10 and time.monotonic() < deadline:
            time.sleep(0.01)
        node.destroy_timer(publishing)
        assert client.spinning and len(received) >= 10, 'the spin thread died'
    finally:
        for process in busy:
            process.kill()
            process.wait()
        client.close()
        lock.close()


def test_a_wait_that_runs_out_is_a_timeout_and_a_dead_node_is_not():
    healthy = type('Healthy', (), {'check_alive': lambda self: None})()
    began = time.monotonic()
    with pytest.raises(GraphTimeout, match='timed out after 0 s waiting for the answer'):
        Graph.wait(healthy, lambda: False, 0.1, 'the answer')
    assert time.monotonic() - began >= 0.1

    def died() -> None:
        raise GraphError('node bag_recorder_node exited with status 1')

    dead = type('Dead', (), {'check_alive': lambda self: died()})()
    with pytest.raises(GraphError, match='exited') as raised:
        Graph.wait(dead, lambda: False, 10.0, 'the answer')
    assert not isinstance(raised.value, GraphTimeout)


#: A child that spends 0.3 s of CPU, then sleeps.
BUSY = textwrap.dedent("""
    import time
    end = time.process_time() + 0.3
    while time.process_time() < end:
        pass
    time.sleep(60)
    """)


def _busy_process() -> subprocess.Popen:
    """Start a :data:`BUSY` child; return it once it has spent its 0.3 s of CPU."""
    child = subprocess.Popen([sys.executable, '-c', BUSY])
    deadline = time.monotonic() + 30.0
    while cpu_seconds(child.pid) < 0.3 and time.monotonic() < deadline:
        time.sleep(0.05)
    return child


def test_the_cpu_of_a_stopped_process_adds_to_its_successor_under_the_same_name():
    ledger = CpuLedger()
    first = _busy_process()
    second = None
    try:
        spent = ledger.totals({'busy_node': first})['busy_node']
        assert spent >= 0.3
        ledger.stopping('busy_node', first)
        first.kill()
        first.wait()  # reaped: a ledger that read it now would fail or read another pid
        booked = ledger.totals({'busy_node': first})['busy_node']
        assert spent <= booked < spent + 0.1
        second = _busy_process()
        assert ledger.totals({'busy_node': second})['busy_node'] >= booked + 0.3
    finally:
        for child in (first, second):
            if child is not None:
                child.kill()
                child.wait()
