"""The launch file: it parses, installs with the package, and sets only parameters the node declares.

The ``launch`` package has no wheel for Jazzy on PyPI, so the file is read with ``ast``, not run.
"""

from __future__ import annotations

import ast
from pathlib import Path

from contact_state_estimator.estimation.parameters import SPECS

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'launch' / 'contact_state_estimator.launch.py'


def _tree() -> ast.Module:
    return ast.parse(LAUNCH.read_text(), str(LAUNCH))


def test_it_parses_and_defines_generate_launch_description():
    names = {node.name for node in _tree().body if isinstance(node, ast.FunctionDef)}
    assert 'generate_launch_description' in names


def test_it_names_only_parameters_the_node_declares():
    tree = _tree()
    node = next(f for f in tree.body if isinstance(f, ast.FunctionDef) and f.name == '_node')
    dicts = [d for d in ast.walk(node) if isinstance(d, ast.Dict)]   # the parameters it sets itself
    parameters = {k.value for d in dicts for k in d.keys if isinstance(k, ast.Constant) and isinstance(k.value, str)}
    assert parameters == {'task_file'} and parameters <= set(SPECS)


def test_the_executable_and_remaps_are_the_node_s():
    text = LAUNCH.read_text()
    assert "executable='contact_state_estimator'" in text and "('wrench', value['wrench_topic'])" in text


def test_setup_installs_it():
    assert "glob('launch/*.launch.py')" in (ROOT / 'setup.py').read_text()
