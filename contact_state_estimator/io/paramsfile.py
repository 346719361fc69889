"""Reading ROS 2 params files for the offline tools, the way the node sees them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import TaskError
from ..tasks.taskfile import parse_yaml, read_text

NODE_NAME = 'contact_state_estimator'


def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for key, item in value.items():
            _flatten(f'{prefix}.{key}' if prefix else str(key), item, out)
    else:
        out[prefix] = value


def _applies(key: str) -> bool:
    name = key.strip('/').split('/')[-1]
    return key.strip('/') == '**' or name == NODE_NAME


def load_params_file(path: str | Path) -> dict[str, Any]:
    """Parameters (dotted names) that a params file gives the node, in file order.

    Sections for ``/**`` and for any namespace's ``contact_state_estimator``
    apply, later ones overriding earlier ones, as with ``--params-file``.
    """
    source = str(path)
    data = parse_yaml(read_text(path), source)
    if not isinstance(data, dict):
        raise TaskError(f'{source}: expected a mapping of node names to ros__parameters')
    values: dict[str, Any] = {}
    for key, section in data.items():
        if not isinstance(key, str) or not _applies(key):
            continue
        if not isinstance(section, dict) or not isinstance(section.get('ros__parameters'), dict):
            raise TaskError(f'{source}: {key}: expected a mapping with ros__parameters')
        _flatten('', section['ros__parameters'], values)
    return values
