"""The docs say what the code does: the README's length, the generated parts, and every shell command shown.

Each page's ``sh`` blocks are split into commands and, in order, run (the offline tools, in a scratch copy of
``config/`` with ``/tmp`` redirected, their output checked against the figures the text quotes; the node
started and stopped), checked against ``--help`` (synopses, benchmark runs), or skipped with the reason.
"""

from __future__ import annotations

import csv
from pathlib import Path
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time

import pytest

from contact_state_estimator.estimation.parameters import PARAMETERS

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'docs'))
import generated_text  # noqa: E402 - docs/ is not a package

PAGES = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]
BLOCK = re.compile(r'^```(?:sh|bash)\n(.*?)^```', re.MULTILINE | re.DOTALL)
BIN = Path(sys.executable).parent
SHARED = ROOT.parent / 'shared'

#: Commands not run, by their first word, and why.
NOT_RUN = {
    'make': 'a make target: the quick start (make demo, make test) and CI run these; the others take minutes',
    'ros2': 'needs a ROS 2 install (no ros2cli wheel exists); test_colcon_build.py runs the installed node',
    'colcon': 'a colcon build: test_colcon_build.py runs scripts/colcon_build.sh, the route for the wheels',
    'rosdep': 'needs a ROS 2 install and root', 'pip': 'changes the machine', 'git': 'needs the network',
    'source': 'changes the shell', 'mkdir': 'a step of the ROS 2 install route', 'cd': 'a step of the ROS 2 '
    'install route',
}
#: What the output of a command must hold: (page, a part of the command) -> the figures the text quotes.
QUOTED = {
    ('tuning.md', 'estimate ../shared/data/real/ur3_wrench_noforces.bag'): [
        '2462 samples over 19.688 s', 'bias.force  -28.6568, -10.5897, -2.28871 N',
        'bias.torque -8.07863, -2.13838, 1.95642 N*m', re.compile(r'fx .* 2\.45374  N'),
        re.compile(r'fy .* 1\.13499  N'), re.compile(r'tau .* 0\.155868  N\*m')],
    ('tuning.md', 'replay ../shared/data/real/ur3_wrench_noforces.bag'): [
        '2462 classified', '0 with no compatible situation, 2462 uninformative', 'at the end free'],
    ('tuning.md', 'replay ../shared/data/real/ur3_wrench.bag'): [
        '7718 samples', '7584 with no compatible situation'],
    ('tuning.md', 'estimate ../shared/data/real/ur3_wrench.bag --end 15'): [
        'bias.force  -13.0104, -7.44755, 8.96552 N'],
    ('tuning.md', 'tune sweep'): [
        re.compile(r'^ +1 .* 4 +0\.0017', re.M), re.compile(r'^ +5 .* 4 +0\.0017', re.M),
        re.compile(r'^ +8 .* 3 +0\.0013', re.M), 'recommendation: factor 1 '],
    ('tools.md', 'tune sweep'): [
        re.compile(r'^ +1 .* 4 +0\.0017', re.M), re.compile(r'^ +8 .* 3 +0\.0013', re.M),
        'recommendation: factor 1 '],
    ('tools.md', 'replay config/examples/block_in_corner_sequence'): [
        'estimate: 13 changes; at the end seated (probability 1.000)'],
    ('tools.md', 'contact_state_classify'): ['48 rows, 48 classified'],
    ('payload.md', 'tune payload config/examples/turning_payload'): [
        'mass 1.00019 kg, centre of mass [0.012003, -0.00801417, 0.059989] m',
        'conditioning: force system 6.87, torque system 12.4', '1014 samples used, 186 dropped as outliers'],
    ('node.md', 'replay ../shared/data/real/ur3_wrench_noforces.bag'): [
        '0 with no compatible situation, 2462 uninformative'],
}


def _agreement_with_labels(out: Path) -> None:
    """tools.md: "the estimate column matches the labels on 96.7 % of the samples (2320 of 2400)"."""
    with (ROOT / 'config' / 'examples' / 'block_in_corner_sequence_labels.csv').open() as f:
        labels = [(float(row['start']), float(row['end']), row['situation']) for row in csv.DictReader(f)]
    with (out / 'sequence.csv').open() as f:
        rows = list(csv.DictReader(f))
    first = int(rows[0]['bag_time_ns'])
    same = 0
    for row in rows:
        t = (int(row['bag_time_ns']) - first) * 1e-9
        same += row['estimate'] == next(name for start, end, name in labels if start <= t < end)
    assert (same, len(rows)) == (2320, 2400)


#: Further checks of a command's output files: (page, a part of the command) -> a check of the output folder.
CHECKS = {('tools.md', 'replay config/examples/block_in_corner_sequence'): _agreement_with_labels}
#: Files a command writes that must equal the shipped ones (a generated file shipped in the repository).
SAME_AS_SHIPPED = {'contact_state_explicit': 'config/tasks/block_in_corner_explicit.yaml'}


def shell_commands(text: str) -> list[str]:
    """The commands of a markdown text's ``sh`` blocks, continuation lines joined."""
    commands = []
    for block in BLOCK.findall(text):
        commands += [line.strip() for line in block.replace('\\\n', ' ').splitlines() if line.strip()]
    return commands


def test_shell_commands_are_found():
    text = 'x\n```sh\na --b \\\n    c   # note\n\nd\n```\n```text\nnot this\n```\n'
    assert shell_commands(text) == ['a --b      c   # note', 'd']


def test_the_readme_is_read_in_five_minutes():
    lines = (ROOT / 'README.md').read_text().count('\n')
    assert lines <= 300, f'README.md has {lines} lines'


def test_the_node_page_shows_every_parameter_as_the_node_declares_it():
    text = (ROOT / 'docs' / 'node.md').read_text()
    assert generated_text.parameter_table() in text, 'python docs/generated_text.py parameters > the table'


def test_the_tools_page_shows_every_synopsis_as_help_prints_it():
    text = (ROOT / 'docs' / 'tools.md').read_text()
    for command in generated_text.COMMANDS:
        assert generated_text.synopsis(command) in text, f'{" ".join(command)} --help: python docs/generated_text.py'


def _help(argv: list[str]) -> str:
    """The ``--help`` of the tool ``argv`` runs, and of its subcommand if it has one."""
    tool = str(BIN / Path(argv[0]).name) if not argv[0].endswith('.py') else argv[0]
    base = [sys.executable, tool] if tool.endswith('.py') else [tool]
    texts = [subprocess.run([*base, '--help'], capture_output=True, text=True, timeout=120, cwd=ROOT).stdout]
    if len(argv) > 1 and re.fullmatch(r'[a-z_]+', argv[1]):
        texts.append(subprocess.run([*base, argv[1], '--help'], capture_output=True, text=True, timeout=120,
                                    cwd=ROOT).stdout)
    return '\n'.join(texts)


def check_against_help(argv: list[str]) -> None:
    """Every option ``argv`` shows is one its tool's ``--help`` lists; every ``-p NAME:=`` a declared parameter."""
    if Path(argv[0]).name == 'python':
        argv = argv[1:]
    options = set(re.findall(r'(?<![\w-])(--[a-z][\w-]*)', ' '.join(argv))) - {'--ros-args', '--params-file'}
    help_text = _help(argv)
    assert 'usage' in help_text.lower(), argv
    unknown = [option for option in sorted(options) if option not in help_text]
    assert not unknown, f'{" ".join(argv)}: {unknown} not in --help'
    names = {spec.name for spec in PARAMETERS}
    for assignment in re.findall(r'-p ([\w.]+):=', ' '.join(argv)):
        assert assignment in names, f'{assignment}: not a parameter of the node'


def _scratch(tmp_path: Path) -> Path:
    """A working directory like the repository's: a copy of config/, the venv, and ../shared beside it."""
    work = tmp_path / 'repo'
    shutil.copytree(ROOT / 'config', work / 'config')
    (work / '.venv').symlink_to(ROOT / '.venv')
    if SHARED.exists():
        (tmp_path / 'shared').symlink_to(SHARED)
    (tmp_path / 'out').mkdir()
    return work


def _expect(page: str, command: str, output: str) -> None:
    for (where, part), wanted in QUOTED.items():
        if where == page and part in command:
            for figure in wanted:
                found = figure.search(output) if isinstance(figure, re.Pattern) else figure in output
                assert found, f'{page}: `{command}` no longer prints {getattr(figure, "pattern", figure)!r}'


def _run_node(argv: list[str], work: Path) -> None:
    """Start the node as shown, wait for it to say which task it uses, stop it with SIGINT: exit 0."""
    log = work / 'node.log'
    with log.open('w') as out:
        proc = subprocess.Popen(argv, cwd=work, stdout=out, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 60
        while 'started with task' not in log.read_text() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        assert 'started with task' in log.read_text(), log.read_text()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0, log.read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def run_page(page: Path, tmp_path: Path) -> list[str]:
    """Run or check every shell command of ``page``, in order; the skipped ones with their reasons."""
    work = _scratch(tmp_path)
    skipped = []
    for command in shell_commands(page.read_text()):
        argv = shlex.split(command.replace('/tmp/', f'{tmp_path}/out/'), comments=True)
        first = argv[0]
        if first in NOT_RUN or '&&' in argv:
            skipped.append(f'{command}: {NOT_RUN.get(first, NOT_RUN["cd"])}')
        elif not first.startswith('.venv/bin/'):
            check_against_help(argv)   # a synopsis
            skipped.append(f'{command}: a synopsis (checked against --help)')
        elif any('../shared' in arg for arg in argv) and not SHARED.exists():
            skipped.append(f'{command}: needs ../shared/data/real (absent)')
        elif any(arg.startswith(f'{tmp_path}/out/') and not Path(arg).exists() and arg.endswith('.yaml')
                 and argv[argv.index(arg) - 1] in ('--params-file',) for arg in argv):
            skipped.append(f'{command}: needs the file an earlier, skipped command writes')
        elif argv[1:3] == ['-m', 'pytest']:
            skipped.append(f'{command}: the test suite itself')
        elif first.endswith('/python'):
            check_against_help(argv)   # a benchmark run: minutes
            skipped.append(f'{command}: a benchmark run of minutes (checked against --help)')
        elif Path(first).name == 'contact_state_estimator':
            check_against_help(argv)
            _run_node(argv, work)
        else:
            done = subprocess.run(argv, cwd=work, capture_output=True, text=True, timeout=600)
            assert done.returncode == 0, f'{page.name}: `{command}` exit {done.returncode}: {done.stderr}'
            _expect(page.name, command, done.stdout + done.stderr)
            for (where, part), check in CHECKS.items():
                if where == page.name and part in command:
                    check(tmp_path / 'out')
            shipped = SAME_AS_SHIPPED.get(Path(first).name)
            if shipped:
                assert (work / shipped).read_text() == (ROOT / shipped).read_text(), f'{shipped} is stale'
    return skipped


@pytest.mark.heavy(15)
@pytest.mark.parametrize('page', PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_shell_command_of_the_docs_runs_or_is_checked(page, tmp_path):
    skipped = run_page(page, tmp_path)
    if skipped:
        print(f'{page.relative_to(ROOT)}, not run:\n  ' + '\n  '.join(skipped))


def test_every_quoted_figure_belongs_to_a_command_shown():
    for page, part in QUOTED:
        assert any(part in command for command in shell_commands((ROOT / 'docs' / page).read_text())), (page, part)
