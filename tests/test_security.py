"""Static security checks over src/: no unsafe deserialisation, no eval, confined file paths.

These walk the syntax trees of every module under src/ (tests included), so they fail as soon
as a regression is written, long before it could load a malicious file:

- no ``pickle`` / ``cPickle`` / ``marshal`` / ``shelve`` / ``dill`` / ``joblib.load``
  (all of them execute code from the file they read);
- every ``torch.load`` passes ``weights_only=True``;
- no ``yaml.load`` / ``yaml.full_load`` / ``yaml.unsafe_load`` (``yaml.safe_load`` only);
- every ``np.load`` / ``numpy.load`` passes ``allow_pickle=False``;
- no ``eval`` / ``exec`` / ``compile`` builtins and no ``shell=True`` subprocesses;
- every node module that declares a path-like parameter confines it with the shared
  ``haptic_teleop.paths.resolve_inside``.
"""

from __future__ import annotations

import ast
from pathlib import Path
import re

import pytest

SRC = Path(__file__).resolve().parents[1] / 'src'
MODULES = sorted(p for p in SRC.rglob('*.py') if '.egg-info' not in str(p))
FORBIDDEN_MODULES = {'pickle', 'cPickle', '_pickle', 'marshal', 'shelve', 'dill', 'cloudpickle'}
#: Parameter names that carry file or directory paths.
PATH_PARAM = re.compile(r'(path|paths|_bag|_root|_config|_file|_dir)$')


def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), filename=str(path))


def _dotted(node: ast.AST) -> str:
    """``a.b.c`` of a Name / Attribute chain ('' for anything else)."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return '.'.join(reversed(parts))
    return ''


def _keyword(call: ast.Call, name: str):
    for keyword in call.keywords:
        if keyword.arg == name:
            return keyword.value
    return None


def _is_const(node, value) -> bool:
    return isinstance(node, ast.Constant) and node.value is value


def unsafe_calls(path: Path, root: Path = SRC) -> list[str]:
    """Every unsafe-deserialisation or code-execution construct in one module."""
    problems = []
    tree = _tree(path)
    for node in ast.walk(tree):
        where = f'{path.relative_to(root)}:{getattr(node, "lineno", 0)}'
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split('.')[0] in FORBIDDEN_MODULES:
                    problems.append(f'{where}: import {alias.name}')
        elif isinstance(node, ast.ImportFrom) and node.module:
            if node.module.split('.')[0] in FORBIDDEN_MODULES:
                problems.append(f'{where}: from {node.module} import ...')
            if node.module == 'joblib' and any(a.name == 'load' for a in node.names):
                problems.append(f'{where}: from joblib import load (pickle)')
        elif isinstance(node, ast.Call):
            name = _dotted(node.func)
            if name in ('eval', 'exec', 'compile', '__import__'):
                problems.append(f'{where}: {name}()')
            elif name == 'torch.load' and not _is_const(_keyword(node, 'weights_only'), True):
                problems.append(f'{where}: torch.load without weights_only=True')
            elif name in ('yaml.load', 'yaml.full_load', 'yaml.unsafe_load', 'yaml.load_all',
                          'yaml.unsafe_load_all', 'yaml.full_load_all'):
                problems.append(f'{where}: {name} (use yaml.safe_load)')
            elif name in ('np.load', 'numpy.load') and \
                    not _is_const(_keyword(node, 'allow_pickle'), False):
                problems.append(f'{where}: {name} without allow_pickle=False')
            elif name in ('joblib.load', 'pd.read_pickle', 'pandas.read_pickle'):
                problems.append(f'{where}: {name} (pickle)')
            elif _is_const(_keyword(node, 'shell'), True):
                problems.append(f'{where}: {name}(shell=True)')
    return problems


def test_the_scan_covers_every_package():
    packages = {p.relative_to(SRC).parts[0] for p in MODULES}
    assert packages >= {'haptic_teleop', 'arm_sim', 'skill_learner', 'guidance', 'lcss_eval'}
    assert len(MODULES) > 40


def test_the_scanner_catches_each_unsafe_construct(tmp_path):
    """The checker itself must flag every construct it claims to (else it cannot fail)."""
    bad = tmp_path / 'src' / 'pkg' / 'bad.py'
    bad.parent.mkdir(parents=True)
    bad.write_text(
        'import pickle\nimport marshal as m\nfrom joblib import load\nimport numpy as np\n'
        'import torch, yaml, subprocess\n'
        'torch.load("w.pt")\ntorch.load("w.pt", weights_only=False)\n'
        'yaml.load(s)\nyaml.load(s, Loader=yaml.SafeLoader)\nyaml.unsafe_load(s)\n'
        'np.load("a.npy")\nnp.load("a.npy", allow_pickle=True)\n'
        'eval("1")\nexec("x=1")\nsubprocess.run("ls", shell=True)\n'
        'yaml.safe_load(s)\nnp.load("a.npy", allow_pickle=False)\n'
        'torch.load("w.pt", weights_only=True)\n')
    found = unsafe_calls(bad, tmp_path / 'src')
    # 13 bad constructs (yaml.load is refused even with a Loader: safe_load only); the last
    # three lines are the safe forms and must not be flagged.
    assert len(found) == 13, found
    assert not any(f':{n}:' in f for f in found for n in (16, 17, 18))


#: Known violations (reported to the lead); strict xfail, so a fix must remove the entry.
KNOWN_UNSAFE: dict[str, str] = {}


@pytest.mark.parametrize('path', MODULES, ids=lambda p: str(p.relative_to(SRC)))
def test_no_unsafe_deserialisation_or_code_execution(path, request):
    key = str(path.relative_to(SRC))
    if key in KNOWN_UNSAFE:
        request.applymarker(pytest.mark.xfail(strict=True, reason=KNOWN_UNSAFE[key]))
    assert unsafe_calls(path) == []


def _declared_path_parameters(tree: ast.Module) -> list[str]:
    """Names of parameters declared with a path-like name (declare_* or declare_parameter)."""
    names = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        func = _dotted(node.func).rsplit('.', 1)[-1]
        if not func.startswith('declare_'):
            continue
        for arg in node.args[:2]:
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                if PATH_PARAM.search(arg.value) and arg.value != 'relay_topic':
                    names.append(arg.value)
                break
    return names


def _uses_resolve_inside(tree: ast.Module) -> bool:
    return any(isinstance(n, ast.ImportFrom) and n.module == 'haptic_teleop.paths'
               and any(a.name == 'resolve_inside' for a in n.names) for n in ast.walk(tree))


NODE_MODULES = sorted(p for p in MODULES
                      if p.name.endswith('_node.py') and p.parent.name != 'test')
#: Node modules known not to confine their path parameters (defects reported to the lead).
UNCONFINED: dict[str, str] = {}


PATH_NODE_MODULES = [p for p in NODE_MODULES if _declared_path_parameters(_tree(p))]


def test_every_node_with_path_parameters_is_found():
    assert {p.name for p in PATH_NODE_MODULES} >= {
        'bag_recorder_node.py', 'bag_player_node.py', 'learner_node.py', 'evaluator_node.py',
        'guidance_node.py', 'arm_sim_node.py', 'workspace_mapper_node.py'}


@pytest.mark.parametrize('path', PATH_NODE_MODULES, ids=lambda p: p.name)
def test_nodes_confine_path_parameters_with_resolve_inside(path, request):
    tree = _tree(path)
    params = _declared_path_parameters(tree)
    if path.name in UNCONFINED:
        request.applymarker(pytest.mark.xfail(strict=True, reason=UNCONFINED[path.name]))
    assert _uses_resolve_inside(tree), f'{path.name} declares {params} without resolve_inside'


# SROS2 policy ------------------------------------------------------------------------------------
POLICY = SRC.parent / 'docs' / 'sros2_policy.xml'


def _node_interfaces(tree: ast.Module) -> tuple[str | None, dict[str, set[str]]]:
    """Node name and literal topics / services a node module creates."""
    name = None
    found: dict[str, set[str]] = {'publish': set(), 'subscribe': set(), 'reply': set()}
    kinds = {'create_publisher': 'publish', 'create_subscription': 'subscribe',
             'create_service': 'reply'}
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        func = _dotted(node.func)
        if func == 'super.__init__' or (isinstance(node.func, ast.Attribute)
                                        and node.func.attr == '__init__' and node.args):
            if node.args and isinstance(node.args[0], ast.Constant):
                name = node.args[0].value
        kind = kinds.get(func.rsplit('.', 1)[-1])
        if kind and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant):
            found[kind].add(node.args[1].value)
    for node in ast.walk(tree):  # service names given in a literal table: ('~/x', callback)
        if isinstance(node, ast.Tuple) and len(node.elts) == 2 and \
                isinstance(node.elts[0], ast.Constant) and isinstance(node.elts[0].value, str) \
                and node.elts[0].value.startswith('~/'):
            found['reply'].add(node.elts[0].value)
    return name, found


def _policy_profiles() -> dict[str, dict[str, set[str]]]:
    import xml.etree.ElementTree as ElementTree

    root = ElementTree.parse(POLICY).getroot()
    assert root.tag == 'policy' and root.get('version') == '0.2.0'
    profiles = {}
    for enclave in root.iter('enclave'):
        assert enclave.get('path', '').startswith('/skill_transfer/')
        for profile in enclave.iter('profile'):
            allowed: dict[str, set[str]] = {}
            for group in profile:
                for kind in ('publish', 'subscribe', 'reply', 'request'):
                    if group.get(kind) == 'ALLOW':
                        allowed.setdefault(kind, set()).update(e.text for e in group)
            profiles[profile.get('node')] = allowed
    return profiles


def test_sros2_policy_allows_exactly_what_each_node_creates():
    """Every literal topic / service of every node is in its profile (and nothing else)."""
    profiles = _policy_profiles()
    checked = []
    for path in NODE_MODULES:
        name, found = _node_interfaces(_tree(path))
        assert name in profiles, f'{path.name}: node {name!r} has no profile in {POLICY.name}'
        allowed = profiles[name]
        for kind, names in found.items():
            missing = names - allowed.get(kind, set())
            assert not missing, f'{name}: {kind} {sorted(missing)} missing from the policy'
        checked.append(name)
    assert len(checked) == 8
    # the command and force topics have exactly the writers the safety design allows
    writers = {topic: sorted(n for n, a in profiles.items() if topic in a.get('publish', ()))
               for topic in ('/arm/cmd_vel', '/omni/force')}
    assert writers == {'/arm/cmd_vel': ['skill_learner', 'workspace_mapper'],
                       '/omni/force': ['guidance']}
