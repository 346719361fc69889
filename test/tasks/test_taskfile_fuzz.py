"""Fuzzing the task-file loader: any text ends in a Task or a one-line TaskError, quickly.

Two sources of input: random YAML documents (random nested values, dumped),
and mutations of the shipped task files (bytes deleted, repeated, replaced or
inserted from YAML's own punctuation), which stay close to valid files and so
reach deep into the validation.
"""

from __future__ import annotations

from pathlib import Path

from fuzzing import Outcomes, fuzz_settings
from hypothesis import given
from hypothesis import strategies as st
import pytest
import yaml

from contact_state_estimator import TaskError
from contact_state_estimator.tasks.task import Task
from contact_state_estimator.tasks.taskfile import parse_yaml, task_from_dict

ROOT = Path(__file__).resolve().parents[2]
EXPLICIT = (ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml').read_text()
GEOMETRIC = (ROOT / 'config' / 'tasks' / 'block_in_corner.yaml').read_text()
TOKENS = [':', ': ', '-', '- ', '[', ']', '{', '}', ',', '&a', '*a', '!!str', '!x', '#', '"', "'", '\n', '  ',
          '0', '1e300', '-1', '.nan', '.inf', '1e-9', '99999999999999999999', 'null', 'true', '? ', '<<: ',
          '\t', '\x00', '\ufeff', '\u00e9', 'region', 'normal', 'friction', 'situations', 'basic_contacts']


def load(text: str) -> Task:
    task = task_from_dict(parse_yaml(text, 'fuzz.yaml'), 'fuzz.yaml')
    assert isinstance(task, Task)
    return task


def check(outcomes: Outcomes, text: str) -> None:
    def action() -> Task:
        try:
            return load(text)
        except TaskError as exc:
            assert '\n' not in str(exc) and str(exc).startswith('fuzz.yaml'), str(exc)
            raise
    outcomes.run(action, (TaskError,))


scalars = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True), st.text(max_size=12))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=8), inner, max_size=5)), max_leaves=40)
task_like = st.fixed_dictionaries({'task': scalars, 'basic_contacts': values, 'situations': values},
                                  optional={'frame_id': scalars, 'moving': values, 'static': values,
                                            'uncertainty': values, 'domains': scalars})


@pytest.fixture(scope='module')
def random_outcomes():
    outcomes = Outcomes('task loader, random YAML')
    yield outcomes
    outcomes.report()


@pytest.fixture(scope='module')
def mutation_outcomes():
    outcomes = Outcomes('task loader, mutated shipped files')
    yield outcomes
    outcomes.report()


@pytest.mark.heavy(8)
@fuzz_settings(600)
@given(st.one_of(values, task_like))
def test_random_yaml_documents(random_outcomes, document):
    check(random_outcomes, yaml.safe_dump(document, allow_unicode=True))


@fuzz_settings(300)
@given(st.text(max_size=300))
def test_random_text(random_outcomes, text):
    check(random_outcomes, text)


@st.composite
def mutated(draw, base: str):
    text = base
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 40)))
        kind = draw(st.sampled_from(['delete', 'repeat', 'replace', 'insert']))
        if kind == 'delete':
            text = text[:i] + text[j:]
        elif kind == 'repeat':
            text = text[:j] + text[i:j] * draw(st.integers(2, 4)) + text[j:]
        else:
            token = draw(st.sampled_from(TOKENS) | st.text(max_size=3))
            text = text[:i] + token + (text[i + 1:] if kind == 'replace' else text[i:])
    return text


@pytest.mark.heavy(15)
@fuzz_settings(500)
@given(mutated(EXPLICIT))
def test_mutations_of_the_explicit_example(mutation_outcomes, text):
    check(mutation_outcomes, text)


@fuzz_settings(40)
@given(mutated(GEOMETRIC))
def test_mutations_of_the_geometric_example(mutation_outcomes, text):
    """Fewer: a valid geometric file takes about a second to derive."""
    check(mutation_outcomes, text)
