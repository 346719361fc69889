"""The parts of the docs that are generated: each tool's synopsis and the node's parameter table.

``python docs/generated_text.py synopses`` prints every console script's ``--help`` synopsis (docs/tools.md
holds them; the width is fixed, COLUMNS=100, so that argparse wraps them alike); ``python
docs/generated_text.py parameters`` prints the parameter table of docs/node.md. test/test_docs.py compares.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import subprocess
import sys

#: Every console script, and the subcommands whose own usage is worth a line.
COMMANDS = [['contact_state_estimator'], ['contact_state_classify'], ['contact_state_replay'],
            ['contact_state_tune', 'estimate'], ['contact_state_tune', 'sweep'], ['contact_state_tune', 'payload'],
            ['contact_state_plot'],
            ['contact_state_situations'], ['contact_state_explicit'], ['contact_state_ctl'],
            ['contact_state_demo']]


def synopsis(command: list[str]) -> str:
    """The usage paragraph of ``command --help`` (up to its first blank line)."""
    binary = Path(sys.executable).parent / command[0]
    done = subprocess.run([str(binary), *command[1:], '--help'], capture_output=True, text=True, timeout=120,
                          env={**os.environ, 'COLUMNS': '100'})
    paragraph = []
    for line in done.stdout.splitlines():
        if not line.strip():
            break
        paragraph.append(line.rstrip())
    return '\n'.join(paragraph)


def synopses() -> str:
    """Every synopsis, each in a ``text`` block."""
    return ''.join(f'```text\n{synopsis(command)}\n```\n\n' for command in COMMANDS)


def parameter_table() -> str:
    """The node's parameters (``estimation.parameters.PARAMETERS``) as a markdown table."""
    from contact_state_estimator.estimation.parameters import PARAMETERS

    rows = ['| name | type | default | unit | meaning |', '|---|---|---|---|---|']
    for spec in PARAMETERS:
        default = repr(spec.default) if spec.default == '' else (
            repr(list(spec.default)) if isinstance(spec.default, (list, tuple)) else str(spec.default))
        meaning = spec.description.rstrip('.') + '.'
        if spec.constraint_text:
            meaning += f' ({spec.constraint_text})'
        rows.append(f'| `{spec.name}` | {spec.kind} | `{default}` | {spec.unit} | {meaning} |')
    return '\n'.join(rows) + '\n'


def main() -> int:
    """Print the part of the docs asked for."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('part', choices=['synopses', 'parameters'])
    args = parser.parse_args()
    sys.stdout.write(synopses() if args.part == 'synopses' else parameter_table())
    return 0


if __name__ == '__main__':
    sys.exit(main())
