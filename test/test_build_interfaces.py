"""The CMake-free build of contact_state_msgs (scripts/build_interfaces.py) and what it installed."""

from __future__ import annotations

from pathlib import Path
import re
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'scripts'))

import build_interfaces  # noqa: E402

PACKAGE = ROOT / 'contact_state_msgs'


def test_cmake_lists_every_interface_file_and_nothing_else():
    files, deps = build_interfaces.interfaces_of(PACKAGE)
    on_disk = sorted(str(p.relative_to(PACKAGE)) for p in PACKAGE.glob('*/*') if p.suffix in ('.msg', '.srv'))
    assert sorted(files) == on_disk
    assert {'std_msgs', 'geometry_msgs'} <= set(deps) and 'service_msgs' in deps   # a .srv is there
    xml = (PACKAGE / 'package.xml').read_text()
    for dep in ('std_msgs', 'geometry_msgs'):
        assert f'<depend>{dep}</depend>' in xml


def test_the_build_is_installed_in_this_environment():
    manifest = Path(sys.prefix) / 'share' / 'contact_state_msgs' / 'pypi_build_manifest.txt'
    if not manifest.exists():
        pytest.skip('contact_state_msgs was not built by make venv here (a colcon or system install?)')
    installed = [Path(line) for line in manifest.read_text().splitlines() if line]
    assert installed and all(p.exists() for p in installed)
    names = {p.name for p in installed}
    for suffix in ('rosidl_generator_c', 'rosidl_typesupport_c', 'rosidl_typesupport_fastrtps_c',
                   'rosidl_typesupport_introspection_c', 'rosidl_generator_py'):
        assert f'libcontact_state_msgs__{suffix}.so' in names


@pytest.mark.parametrize('interface', sorted(p for p in PACKAGE.glob('*/*') if p.suffix in ('.msg', '.srv')),
                         ids=lambda p: p.name)
def test_generated_python_has_the_fields_of_the_interface_file(interface):
    import importlib

    module = importlib.import_module(f'contact_state_msgs.{interface.parent.name}')
    kind = getattr(module, interface.stem)
    text = interface.read_text()
    parts = text.split('---') if interface.suffix == '.srv' else [text]
    classes = [kind.Request, kind.Response] if interface.suffix == '.srv' else [kind]
    for part, cls in zip(parts, classes):
        fields = [m.group(2) for m in re.finditer(r'^\s*([\w/\[\]0-9]+)\s+(\w+)', part, re.M)]
        assert list(cls.get_fields_and_field_types()) == fields


def test_missing_cmake_call_is_a_clear_error(tmp_path):
    (tmp_path / 'CMakeLists.txt').write_text('project(x)\n')
    with pytest.raises(build_interfaces.BuildError, match='no rosidl_generate_interfaces call'):
        build_interfaces.interfaces_of(tmp_path)
