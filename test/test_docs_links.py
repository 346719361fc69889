"""Every relative link in the README and docs/ points at a file that exists, and every #anchor at a heading."""

from __future__ import annotations

from functools import cache
from pathlib import Path
import re

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / 'README.md', ROOT / 'CHANGELOG.md', *sorted((ROOT / 'docs').glob('*.md'))]
LINK = re.compile(r'\]\(([^)\s]+)\)')
HEADING = re.compile(r'^#{1,6} (.+?)\s*$', re.MULTILINE)


def anchors(text: str) -> set[str]:
    """The anchors GitHub gives a markdown file's headings: lower case, punctuation dropped, spaces to hyphens,
    and -1, -2, ... on repeats."""
    seen: dict[str, int] = {}
    out = set()
    for heading in HEADING.findall(re.sub(r'^```.*?^```', '', text, flags=re.MULTILINE | re.DOTALL)):
        slug = re.sub(r'[^\w\- ]', '', heading.lower()).replace(' ', '-')
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f'{slug}-{n}')
    return out


def test_anchors_follow_github():
    text = '# The node\n## 1–3. Classification (in process)\n### `contact_state_plot`\n## The node\n'
    assert anchors(text) == {'the-node', '13-classification-in-process', 'contact_state_plot', 'the-node-1'}


@cache
def anchors_of(path: Path) -> frozenset[str]:
    """:func:`anchors` of the markdown file at ``path`` (read once)."""
    return frozenset(anchors(path.read_text()))


def broken_links(doc: Path) -> list[str]:
    """The relative links of ``doc`` that point at no file, or at no heading of a markdown file."""
    broken = []
    for target in LINK.findall(doc.read_text()):
        if target.startswith(('http://', 'https://', 'mailto:')):
            continue
        path, _, anchor = target.partition('#')
        linked = (doc.parent / path).resolve() if path else doc.resolve()
        if not linked.exists():
            broken.append(f'{target}: no such file')
        elif anchor and linked.suffix == '.md' and anchor not in anchors_of(linked):
            broken.append(f'{target}: no such heading')
    return broken


def test_broken_links_are_found(tmp_path):
    (tmp_path / 'other.md').write_text('# Other\n## Its part\n')
    doc = tmp_path / 'doc.md'
    doc.write_text('# Here\n[a](#here) [b](other.md#its-part) [c](https://x.org/y) [d](#gone) [e](missing.md) '
                   '[f](other.md#gone)\n')
    assert broken_links(doc) == ['#gone: no such heading', 'missing.md: no such file', 'other.md#gone: no such heading']


@pytest.mark.parametrize('doc', DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(doc):
    broken = broken_links(doc)
    assert not broken, f'{doc.relative_to(ROOT)}: ' + '; '.join(broken)
