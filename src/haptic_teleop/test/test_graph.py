"""Graph process handling: node processes do not outlive a killed runner; server restarts."""

import os
import signal
import subprocess
import sys
import textwrap
import time

from haptic_teleop.graph import StartLog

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
