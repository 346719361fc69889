"""Build a ROS 2 interface package into a Python environment, without CMake or colcon.

The ``ros-jazzy-*`` wheels ship the rosidl generators as Python modules and
the headers and libraries to compile their output against.  This script does
what ``rosidl_generate_interfaces()`` does for the C and Python
typesupports that rclpy needs with Fast DDS:

1. ``.msg``/``.srv`` to ``.idl`` (rosidl_adapter);
2. type hashes (rosidl_generator_type_description);
3. C code (rosidl_generator_c), the C typesupport dispatch
   (rosidl_typesupport_c), Fast DDS CDR (rosidl_typesupport_fastrtps_c),
   introspection (rosidl_typesupport_introspection_c) and the Python
   bindings (rosidl_generator_py);
4. gcc/g++ into ``lib<pkg>__rosidl_*.so`` in ``<prefix>/lib`` (which the
   wheels' bootstrapper puts on ``LD_LIBRARY_PATH``) and the Python package
   with its extension modules in site-packages; the interface files and the
   ament index marker in ``<prefix>/share``.

The list of interface files and dependencies is read from the package's own
``CMakeLists.txt`` (its ``rosidl_generate_interfaces`` call), so the colcon
build and this one cannot drift apart.  The result is tied to this Python's
minor version and the installed wheel versions; ``make venv`` reruns it when
the interface files change.

Usage: ``python scripts/build_interfaces.py contact_state_msgs [--prefix P] [--build-dir B]``
"""

from __future__ import annotations

import argparse
from concurrent.futures import ThreadPoolExecutor
import contextlib
import io
import json
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys
import sysconfig
import time
from typing import Sequence

#: The typesupports rclpy uses with rmw_fastrtps_cpp (no C++ typesupport needed).
C_TYPESUPPORTS = ('rosidl_typesupport_fastrtps_c', 'rosidl_typesupport_introspection_c')
PY_TYPESUPPORTS = ('rosidl_typesupport_c', *C_TYPESUPPORTS)


class BuildError(RuntimeError):
    """A step of the build failed; the message says which and why."""


def interfaces_of(package_dir: Path) -> tuple[list[str], list[str]]:
    """(interface files relative to the package, dependency packages) from CMakeLists.txt."""
    text = (package_dir / 'CMakeLists.txt').read_text(encoding='utf-8')
    match = re.search(r'rosidl_generate_interfaces\(\s*\$\{PROJECT_NAME\}(.*?)\)', text, re.S)
    if not match:
        raise BuildError(f'{package_dir}/CMakeLists.txt: no rosidl_generate_interfaces call')
    body = match.group(1)
    files = re.findall(r'"([^"]+\.(?:msg|srv|action|idl))"', body)
    deps_match = re.search(r'DEPENDENCIES((?:\s+[A-Za-z0-9_]+)+)', body)
    deps = deps_match.group(1).split() if deps_match else []
    if any(f.endswith(('.srv', '.action')) for f in files):
        deps.append('service_msgs')   # rosidl_generate_interfaces adds it for service events
    if not files:
        raise BuildError(f'{package_dir}/CMakeLists.txt: rosidl_generate_interfaces lists no interface file')
    return files, deps


def _closure(prefix: Path, deps: Sequence[str]) -> list[str]:
    """``deps`` and the interface packages they build on (read from their package.xml)."""
    seen: list[str] = []
    pending = list(deps)
    while pending:
        name = pending.pop(0)
        if name in seen:
            continue
        xml = prefix / 'share' / name / 'package.xml'
        if not xml.exists():
            raise BuildError(f'dependency {name!r} is not installed in {prefix} (no {xml})')
        seen.append(name)
        for dep in re.findall(r'<(?:build_)?depend>([A-Za-z0-9_]+)</(?:build_)?depend>', xml.read_text()):
            if (prefix / 'share' / dep / 'msg').is_dir() or (prefix / 'share' / dep / 'srv').is_dir():
                pending.append(dep)
    return seen


def _write_args(path: Path, **values: object) -> Path:
    path.write_text(json.dumps(values, indent=2), encoding='utf-8')
    return path


def _configure(template: Path, target: Path, package: str) -> None:
    """Fill a ``*.h.in`` CMake template (the visibility-control headers)."""
    text = template.read_text(encoding='utf-8')
    text = text.replace('@PROJECT_NAME@', package).replace('@PROJECT_NAME_UPPER@', package.upper())
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(text, encoding='utf-8')


def _run(command: list[str], what: str) -> None:
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise BuildError(f'{what} failed ({" ".join(command[:3])} ...):\n{result.stdout}{result.stderr}')


def generate(package_dir: Path, build: Path, prefix: Path) -> dict[str, list[Path]]:
    """Run every generator; returns the generated sources per output library."""
    from rosidl_adapter import convert_to_idl
    from rosidl_generator_c import generate_c
    from rosidl_generator_py.generate_py_impl import generate_py
    from rosidl_generator_type_description import generate_type_hash
    from rosidl_typesupport_c import generate_c as generate_typesupport_c
    from rosidl_typesupport_fastrtps_c import generate_typesupport_fastrtps_c
    from rosidl_typesupport_introspection_c import generate_c as generate_introspection_c

    package = package_dir.name
    files, deps = interfaces_of(package_dir)
    share = prefix / 'share'
    adapter_dir = build / 'rosidl_adapter' / package
    idl_tuples = []
    for rel in files:
        source = package_dir / rel
        if not source.exists():
            raise BuildError(f'{source}: listed in CMakeLists.txt but missing')
        with contextlib.redirect_stdout(io.StringIO()):   # the adapter narrates every file
            idl = Path(convert_to_idl(package_dir, package, Path(rel), adapter_dir))
        idl_tuples.append(f'{adapter_dir}:{idl.relative_to(adapter_dir)}')
    all_deps = _closure(prefix, deps)
    dep_idls = [f'{name}:{p}' for name in all_deps for p in sorted((share / name).glob('*/*.idl'))]
    interface_files = [str(package_dir / rel) for rel in files]

    td_dir = build / 'rosidl_generator_type_description' / package
    generate_type_hash(str(_write_args(
        build / 'type_description__arguments.json', package_name=package, idl_tuples=idl_tuples,
        output_dir=str(td_dir), include_paths=[f'{n}:{share / n}' for n in all_deps])))
    description_tuples = [f'{t.split(":", 1)[1]}:{td_dir / Path(t.split(":", 1)[1]).with_suffix(".json")}'
                          for t in idl_tuples]

    def args_for(name: str, template_pkg: str, **extra: object) -> str:
        out = build / name / package
        return str(_write_args(
            build / f'{name}__arguments.json', package_name=package, idl_tuples=idl_tuples,
            ros_interface_dependencies=dep_idls, output_dir=str(out),
            template_dir=str(share / template_pkg / 'resource'),
            target_dependencies=[*interface_files, *(t.split(':', 1)[0] + '/' + t.split(':', 1)[1]
                                                    for t in idl_tuples)],
            **extra))

    sources: dict[str, list[Path]] = {}
    generate_c(args_for('rosidl_generator_c', 'rosidl_generator_c',
                        type_description_tuples=description_tuples, ros_interface_files=interface_files))
    generate_typesupport_c(args_for('rosidl_typesupport_c', 'rosidl_typesupport_c'), list(C_TYPESUPPORTS))
    generate_typesupport_fastrtps_c(args_for('rosidl_typesupport_fastrtps_c',
                                             'rosidl_typesupport_fastrtps_c'))
    generate_introspection_c(args_for('rosidl_typesupport_introspection_c',
                                      'rosidl_typesupport_introspection_c'))
    # (generator, its sources, whether it has a visibility-control header to fill)
    for name, pattern, visibility in (('rosidl_generator_c', '*.c', True),
                                      ('rosidl_typesupport_c', '*.cpp', False),
                                      ('rosidl_typesupport_fastrtps_c', '*.cpp', True),
                                      ('rosidl_typesupport_introspection_c', '*.c', True)):
        out = build / name / package
        if visibility:
            _configure(share / name / 'resource' / f'{name}__visibility_control.h.in',
                       out / 'msg' / f'{name}__visibility_control.h', package)
        sources[name] = sorted(out.rglob(pattern))

    py_out = build / 'rosidl_generator_py' / package
    py_out.mkdir(parents=True, exist_ok=True)
    (py_out / '__init__.py').write_text('', encoding='utf-8')
    generate_py(args_for('rosidl_generator_py', 'rosidl_generator_py'), list(PY_TYPESUPPORTS))
    sources['rosidl_generator_py'] = sorted(p for p in py_out.rglob('*_s.c'))
    for ts in PY_TYPESUPPORTS:
        sources[f'ep:{ts}'] = [py_out / f'_{package}_s.ep.{ts}.c']
    return sources


def compile_all(package: str, sources: dict[str, list[Path]], build: Path, prefix: Path,
                deps: Sequence[str]) -> dict[str, Path]:
    """Compile every library and extension module; returns output name -> built file."""
    import numpy

    lib = prefix / 'lib'
    includes = [f'-I{build / d}' for d in ('rosidl_generator_c', 'rosidl_typesupport_fastrtps_c',
                                           'rosidl_typesupport_introspection_c', 'rosidl_generator_py')]
    includes.append(f'-I{prefix / "include"}')
    includes += [f'-I{d}' for d in sorted((prefix / 'include').iterdir()) if d.is_dir()]
    includes += [f'-I{sysconfig.get_paths()["include"]}', f'-I{numpy.get_include()}']
    objects = build / 'obj'
    out_dir = build / 'out'
    objects.mkdir(parents=True, exist_ok=True)
    out_dir.mkdir(parents=True, exist_ok=True)

    def dep_libs(suffix: str) -> list[str]:
        return [f'-l{d}__{suffix}' for d in deps if (lib / f'lib{d}__{suffix}.so').exists()]

    own = f'-l{package}__'   # our own libraries are linked from out_dir
    plan: list[tuple[str, str, list[str], list[str]]] = [   # (target, key, defines, libraries)
        (f'lib{package}__rosidl_generator_c.so', 'rosidl_generator_c',
         [f'-DROSIDL_GENERATOR_C_BUILDING_DLL_{package}'],
         [*dep_libs('rosidl_generator_c'), '-lrosidl_runtime_c', '-lrcutils']),
        (f'lib{package}__rosidl_typesupport_fastrtps_c.so', 'rosidl_typesupport_fastrtps_c',
         [f'-DROSIDL_TYPESUPPORT_FASTRTPS_C_BUILDING_DLL_{package}'],
         [f'{own}rosidl_generator_c', *dep_libs('rosidl_typesupport_fastrtps_c'),
          *dep_libs('rosidl_generator_c'), '-lrosidl_typesupport_fastrtps_c',
          '-lrosidl_typesupport_fastrtps_cpp', '-lrosidl_runtime_c', '-lfastcdr', '-lrcutils']),
        (f'lib{package}__rosidl_typesupport_introspection_c.so', 'rosidl_typesupport_introspection_c',
         [f'-DROSIDL_TYPESUPPORT_INTROSPECTION_C_BUILDING_DLL_{package}'],
         [f'{own}rosidl_generator_c', *dep_libs('rosidl_typesupport_introspection_c'),
          '-lrosidl_typesupport_introspection_c', '-lrosidl_runtime_c']),
        (f'lib{package}__rosidl_typesupport_c.so', 'rosidl_typesupport_c',
         [f'-DROSIDL_GENERATOR_C_BUILDING_DLL_{package}', f'-DROSIDL_TYPESUPPORT_C_BUILDING_DLL_{package}'],
         [f'{own}rosidl_generator_c', *dep_libs('rosidl_typesupport_c'), '-lrosidl_typesupport_c',
          '-lrosidl_runtime_c']),
        (f'lib{package}__rosidl_generator_py.so', 'rosidl_generator_py', [],
         [f'{own}rosidl_generator_c', f'{own}rosidl_typesupport_c', *dep_libs('rosidl_generator_py'),
          *dep_libs('rosidl_generator_c'), '-lrosidl_runtime_c']),
    ]
    for ts in PY_TYPESUPPORTS:
        plan.append((f'{package}_s__{ts}.so', f'ep:{ts}', [],
                     [f'{own}rosidl_generator_py', f'{own}rosidl_generator_c', f'{own}{ts}',
                      f'{own}rosidl_typesupport_c', '-lrosidl_runtime_c', '-lrosidl_typesupport_c']))

    def compile_one(source: Path, defines: list[str]) -> Path:
        cpp = source.suffix == '.cpp'
        target = objects / (source.relative_to(build).as_posix().replace('/', '__') + '.o')
        command = ['g++' if cpp else 'gcc', '-std=c++17' if cpp else '-std=c11', '-O2', '-fPIC', '-w',
                   *defines, *includes, '-c', str(source), '-o', str(target)]
        _run(command, f'compiling {source.name}')
        return target

    built: dict[str, Path] = {}
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        for target, key, defines, libraries in plan:
            objs = list(pool.map(lambda s, d=defines: compile_one(s, d), sources[key]))
            output = out_dir / target
            rpath = '$ORIGIN' if target.startswith('lib') else '$ORIGIN/../../..'
            _run(['g++', '-shared', '-o', str(output), *map(str, objs), f'-L{out_dir}', f'-L{lib}',
                  *libraries, f'-Wl,-rpath,{rpath}',
                  # Python's own symbols come from the interpreter at import time.
                  '-Wl,--as-needed' if 'py' in key or key.startswith('ep:') else '-Wl,--no-undefined'],
                 f'linking {target}')
            built[target] = output
    return built


def install(package_dir: Path, build: Path, prefix: Path, built: dict[str, Path]) -> list[Path]:
    """Copy the results into ``prefix``; returns the installed files (also written to a manifest)."""
    package = package_dir.name
    site = Path(sysconfig.get_paths(vars={'base': str(prefix), 'platbase': str(prefix)})['purelib'])
    target_pkg = site / package
    if target_pkg.exists():
        shutil.rmtree(target_pkg)
    shutil.copytree(build / 'rosidl_generator_py' / package, target_pkg,
                    ignore=shutil.ignore_patterns('*.c', '*.h'))
    installed = sorted(p for p in target_pkg.rglob('*') if p.is_file())
    for name, path in built.items():
        dest = (prefix / 'lib' / name) if name.startswith('lib') else (target_pkg / name)
        shutil.copy2(path, dest)
        installed.append(dest)
    share = prefix / 'share' / package
    if share.exists():
        shutil.rmtree(share)
    share.mkdir(parents=True)
    shutil.copy2(package_dir / 'package.xml', share / 'package.xml')
    files, _ = interfaces_of(package_dir)
    for rel in files:
        stem = Path(rel).with_suffix('')
        (share / stem.parent).mkdir(parents=True, exist_ok=True)
        shutil.copy2(package_dir / rel, share / rel)
        for generated, suffix in ((build / 'rosidl_adapter' / package, '.idl'),
                                  (build / 'rosidl_generator_type_description' / package, '.json')):
            candidate = generated / stem.with_suffix(suffix)
            if candidate.exists():
                shutil.copy2(candidate, share / stem.with_suffix(suffix))
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.write_text('', encoding='utf-8')
    for group in ('rosidl_interfaces',):
        index = prefix / 'share' / 'ament_index' / 'resource_index' / group / package
        index.parent.mkdir(parents=True, exist_ok=True)
        index.write_text('\n'.join(files) + '\n', encoding='utf-8')
    installed += sorted(p for p in share.rglob('*') if p.is_file()) + [marker]
    manifest = share / 'pypi_build_manifest.txt'
    manifest.write_text('\n'.join(str(p) for p in installed) + '\n', encoding='utf-8')
    return installed


def build_package(package_dir: Path, prefix: Path, build: Path) -> list[Path]:
    """The whole build; returns the installed files."""
    package_dir = package_dir.resolve()
    if build.exists():
        shutil.rmtree(build)
    build.mkdir(parents=True)
    _, deps = interfaces_of(package_dir)
    sources = generate(package_dir, build, prefix)
    built = compile_all(package_dir.name, sources, build, prefix, _closure(prefix, deps))
    return install(package_dir, build, prefix, built)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: exit 0 when built and installed, 1 with a one-line reason otherwise."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('package', type=Path, help='the interface package folder (with CMakeLists.txt)')
    parser.add_argument('--prefix', type=Path, default=Path(sys.prefix),
                        help='install prefix (default: this Python environment)')
    parser.add_argument('--build-dir', type=Path, default=None,
                        help='scratch folder (default: build/<package> beside the package)')
    args = parser.parse_args(argv)
    build = args.build_dir or (args.package.resolve().parent / 'build' / args.package.resolve().name)
    start = time.monotonic()
    try:
        installed = build_package(args.package, args.prefix.resolve(), build.resolve())
    except (BuildError, OSError) as exc:
        print(f'build_interfaces: error: {exc}', file=sys.stderr)
        return 1
    print(f'build_interfaces: {args.package.resolve().name}: {len(installed)} files installed into '
          f'{args.prefix} in {time.monotonic() - start:.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
