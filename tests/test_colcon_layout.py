"""Build src/ with colcon and check the layout `ros2 run` resolves, then start each executable.

Node executables (names ending in ``_node``) must start and exit cleanly on SIGINT; command
line tools must answer ``--help``.
"""

from importlib import metadata
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.name for p in (ROOT / 'src').iterdir() if (p / 'package.xml').exists())


def console_scripts(package: str) -> list[str]:
    """Console scripts a package declares (from its installed metadata)."""
    eps = metadata.distribution(package).entry_points
    return sorted(ep.name for ep in eps if ep.group == 'console_scripts')


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp('colcon')
    env = dict(os.environ, PATH=f'{Path(sys.prefix) / "bin"}:{os.environ["PATH"]}')
    result = subprocess.run(
        [str(Path(sys.prefix) / 'bin' / 'colcon'), '--log-base', str(base / 'log'), 'build',
         '--base-paths', str(ROOT / 'src'), '--build-base', str(base / 'build'),
         '--install-base', str(base / 'install')],
        cwd=base, env=env, capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    return base / 'install'


def installed_env(install: Path) -> dict[str, str]:
    """Environment equivalent to sourcing the colcon install's setup script."""
    site = [str(install / pkg / 'lib' / 'python3.11' / 'site-packages') for pkg in PACKAGES]
    prefixes = [str(install / pkg) for pkg in PACKAGES] + [sys.prefix]
    return dict(
        os.environ,
        PYTHONPATH=os.pathsep.join(site),
        AMENT_PREFIX_PATH=os.pathsep.join(prefixes),
    )


def test_every_package_manifest_is_ament_python_format_3() -> None:
    assert len(PACKAGES) == 5
    for package in PACKAGES:
        root = ET.parse(ROOT / 'src' / package / 'package.xml').getroot()
        assert root.get('format') == '3'
        assert root.findtext('name') == package
        assert root.find('export/build_type').text == 'ament_python'
        assert '@' in root.find('maintainer').get('email')


@pytest.mark.slow
def test_colcon_layout_matches_ros2_run(colcon_install: Path) -> None:
    for package in PACKAGES:
        prefix = colcon_install / package
        marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
        assert marker.exists(), marker
        assert (prefix / 'share' / package / 'package.xml').exists()
        for exe in console_scripts(package):
            path = prefix / 'lib' / package / exe
            assert path.exists() and os.access(path, os.X_OK), path


#: Seconds a node of the install may take to serve its parameters. Eight nodes start at once:
#: on a host whose 10 M-step Python loop took 3.4 s, skill_learner_node was still importing
#: torch after 8 s, the fixed wait before.
START_TIMEOUT_S = 120.0


def serving(client_node, exe: str, proc: subprocess.Popen) -> bool:
    """Wait until node ``exe`` serves its parameters (False: it exited or timed out first).

    run_node sets its SIGINT handler before it creates the node, whose parameter services come
    with it. A SIGINT that comes earlier meets the imports: it killed the learner there with a
    traceback, and in a fresh-clone CI run the learner then never stopped.
    """
    from rcl_interfaces.srv import GetParameters

    client = client_node.create_client(GetParameters,
                                       f'/{exe.removesuffix("_node")}/get_parameters')
    deadline = time.monotonic() + START_TIMEOUT_S
    try:
        while not client.service_is_ready():
            if proc.poll() is not None or time.monotonic() > deadline:
                return False
            time.sleep(0.05)
        return True
    finally:
        client_node.destroy_client(client)


@pytest.mark.slow
@pytest.mark.ros
def test_installed_executables_start_and_stop(colcon_install: Path, ros_graph) -> None:
    env = installed_env(colcon_install)
    nodes: dict[str, subprocess.Popen] = {}
    for package in PACKAGES:
        for exe in console_scripts(package):
            path = colcon_install / package / 'lib' / package / exe
            if exe.endswith('_node'):
                nodes[exe] = subprocess.Popen([str(path)], env=env, stdout=subprocess.PIPE,
                                              stderr=subprocess.STDOUT, text=True)
                continue
            result = subprocess.run([str(path), '--help'], env=env, capture_output=True,
                                    text=True, timeout=120)
            assert result.returncode == 0, f'{exe} --help: {result.stdout}{result.stderr}'
    failures = []
    for exe, proc in nodes.items():
        if serving(ros_graph.node, exe, proc):
            proc.send_signal(signal.SIGINT)
        elif proc.poll() is not None:
            failures.append(f'{exe} died at start ({proc.returncode}):\n{proc.stdout.read()}')
        else:
            failures.append(f'{exe} did not start in {START_TIMEOUT_S:.0f} s')
            proc.send_signal(signal.SIGINT)
    for exe, proc in nodes.items():
        try:
            # Long enough for a slow host, short enough to catch a hang: in a CI run on a host
            # whose 10 M-step Python loop took 5.8 s, skill_learner_node took over 20 s to stop.
            output, _ = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            output, _ = proc.communicate()
            failures.append(f'{exe} did not stop on SIGINT:\n{output}')
            continue
        if proc.returncode != 0 and not any(exe in f for f in failures):
            failures.append(f'{exe} exited {proc.returncode} on SIGINT:\n{output}')
    assert not failures, '\n'.join(failures)
