"""The synopsis of every console script, as its ``--help`` prints it (docs/tools.md holds them; a test compares).

``python docs/synopses.py`` prints them; the width is fixed (COLUMNS=100) so that argparse wraps them alike.
"""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys

#: Every console script, and the subcommands whose own usage is worth a line.
COMMANDS = [['contact_state_estimator'], ['contact_state_classify'], ['contact_state_replay'],
            ['contact_state_tune', 'estimate'], ['contact_state_tune', 'sweep'], ['contact_state_plot'],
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


def main() -> int:
    for command in COMMANDS:
        print(f'```text\n{synopsis(command)}\n```\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
