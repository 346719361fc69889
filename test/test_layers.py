"""The tree's layers: imports run downwards only, and only ros/ needs rclpy."""

from __future__ import annotations

import ast
from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'contact_state_estimator'
#: Rank of each subpackage: a module may import only from strictly lower ranks (or its own subpackage).
RANKS = {'errors': 0, 'files': 1, 'threads': 1, 'geometry': 1, 'compiled': 1, 'engines': 2, 'tasks': 3, 'estimation': 4, 'io': 4, 'ros': 5, 'tools': 6,
         '__init__': 7}
#: What "ROS" means for the import guard: rclpy and the generated message packages.
ROS_MODULES = ('rclpy', 'geometry_msgs', 'std_msgs', 'std_srvs', 'diagnostic_msgs', 'rcl_interfaces',
               'visualization_msgs', 'contact_state_msgs')


def _modules() -> list[str]:
    names = []
    for path in sorted(PACKAGE.rglob('*.py')):
        parts = path.relative_to(ROOT).with_suffix('').parts
        names.append('.'.join(parts[:-1] if parts[-1] == '__init__' else parts))
    return names


def _layer(module: str) -> str:
    parts = module.split('.')
    return parts[1] if len(parts) > 1 else '__init__'


def _imports(path: Path, module: str) -> list[str]:
    """Absolute names of the package-internal modules that ``path`` imports."""
    tree = ast.parse(path.read_text())
    package = module if path.name == '__init__.py' else module.rsplit('.', 1)[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')
                base = base[:len(base) - node.level + 1]
                target = '.'.join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ''
            if target.startswith('contact_state_estimator'):
                out.append(target)
        elif isinstance(node, ast.Import):
            out += [a.name for a in node.names if a.name.startswith('contact_state_estimator')]
    return out


@pytest.mark.parametrize('module', _modules())
def test_imports_run_downwards(module: str) -> None:
    path = ROOT / (module.replace('.', '/') + ('/__init__.py' if (ROOT / module.replace('.', '/')).is_dir()
                                                else '.py'))
    mine = _layer(module)
    for target in _imports(path, module):
        theirs = _layer(target)
        if theirs == mine or target == 'contact_state_estimator':
            continue
        assert RANKS[theirs] < RANKS[mine], f'{module} imports {target}: {theirs} is not below {mine}'


def test_every_subpackage_has_a_rank() -> None:
    found = {_layer(m) for m in _modules()}
    assert found <= set(RANKS), found - set(RANKS)


def test_only_ros_imports_rclpy() -> None:
    """Import every module outside ros/ with rclpy and the ROS messages made unimportable."""
    modules = [m for m in _modules() if _layer(m) != 'ros']
    script = f"""
import importlib, importlib.abc, sys
BLOCKED = {ROS_MODULES!r}
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in BLOCKED:
            raise ImportError(f'{{name}} is blocked in this test')
        return None
sys.meta_path.insert(0, Block())
for name in {modules!r}:
    importlib.import_module(name)
loaded = sorted(m for m in sys.modules if m.split('.')[0] in BLOCKED)
assert not loaded, loaded
print(len({modules!r}))
"""
    result = subprocess.run([sys.executable, '-c', script], cwd=ROOT, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert int(result.stdout.split()[-1]) == len(modules)
