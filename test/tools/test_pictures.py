"""The pictures, checked as a reader would look at them: labels, marks, rows, axes (issue 12)."""

from __future__ import annotations

from pathlib import Path
import textwrap

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest

from contact_state_estimator import load_task
from contact_state_estimator.tools.plot import X_LABEL, Y_LABEL, render_figure, sheet_marks
from contact_state_estimator.tools.timeline import EMPTY, Timeline
from contact_state_estimator.tools.tune import SweepRow, recommend, sweep_figure

matplotlib.use('Agg')
ROOT = Path(__file__).resolve().parents[2]
GEOMETRIC = str(ROOT / 'config' / 'tasks' / 'block_in_corner.yaml')
EXPLICIT = str(ROOT / 'config' / 'tasks' / 'block_in_corner_explicit.yaml')
EPS = [0.0625, 0.0625, 0.0007]
#: A second task, unlike the corner: a triangle leaning on a wall.
TRIANGLE = textwrap.dedent('''\
    task: triangle_on_wall
    frame_id: part
    moving:
      polygon: [[0.0, 0.0], [0.05, 0.0], [0.0, 0.04]]
    static:
      wall:
        polygon: [[-0.05, -0.05], [0.0, -0.05], [0.0, 0.1], [-0.05, 0.1]]
      floor:
        polygon: [[0.0, -0.05], [0.2, -0.05], [0.2, 0.0], [0.0, 0.0]]
    uncertainty: {position: 0.001, orientation: 0.01}
    friction: 0.3
    basic_contacts:
      tip_on_wall: {vertex: [moving, 2], edge: [wall, 1]}
      corner_on_floor: {vertex: [moving, 1], edge: [floor, 2]}
    situations:
      free: []
      on_wall: [tip_on_wall]
      on_floor: [corner_on_floor]
      both: [tip_on_wall, corner_on_floor]
    ''')


@pytest.fixture
def triangle(tmp_path):
    path = tmp_path / 'triangle.yaml'
    path.write_text(TRIANGLE)
    return str(path)


def titles(fig) -> list[str]:
    return [ax.get_title() for ax in fig.axes]


def sheet_axes(fig):
    return [ax for ax in fig.axes if ': tau ' in ax.get_title()]


@pytest.mark.parametrize('task_file', ['corner', 'triangle'])
def test_dual_axes_are_labelled_and_readable(task_file, triangle):
    path = GEOMETRIC if task_file == 'corner' else triangle
    fig, panels = render_figure(path)
    try:
        axes = sheet_axes(fig)
        assert len(axes) == panels - 1 == 2 * len(load_task(path).situations)
        for ax in axes:
            assert ax.get_xlabel() == X_LABEL and ax.get_ylabel() == Y_LABEL and '1/m' in X_LABEL
            assert 2 <= len(ax.get_xticks()) <= 9
        parts = next(ax for ax in fig.axes if ax.get_title().startswith('parts'))
        labels = [t.get_text() for t in parts.get_legend().get_texts()]
        assert len(labels) == len(load_task(path).contacts) and all(' rad' in label for label in labels)
        assert fig._suptitle.get_text().startswith(load_task(path).name)
    finally:
        plt.close(fig)


@pytest.mark.parametrize(('task_file', 'count'), [('corner', 4), ('corner', 16), ('peg', 30)])
def test_panels_keep_their_size_and_titles_their_place_for_any_count(task_file, count):
    """Issue 38: ~80 px panels with blank gaps and titles cut at the edge on 19 situations.  Each sheet's
    plot is at least 250 px square at the written resolution, every title lies inside the figure, and no
    two panels overlap."""
    from contact_state_estimator.tools.plot import DPI
    path = GEOMETRIC if task_file == 'corner' else str(ROOT / 'config' / 'tasks' / 'peg_in_hole.yaml')
    names = load_task(path).situation_names[:count]
    assert len(names) == count
    fig, _ = render_figure(path, [0.3, -1.0, 0.001], EPS, names)
    try:
        fig.set_dpi(DPI)
        fig.draw_without_rendering()   # the layout of a draw at DPI, without the pixels (the same extents)
        width, height = fig.bbox.width, fig.bbox.height
        boxes = [ax.get_window_extent() for ax in sheet_axes(fig)]
        assert len(boxes) == 2 * count
        assert min(min(b.width, b.height) for b in boxes) >= 250, min(min(b.width, b.height) for b in boxes)
        for ax in sheet_axes(fig):
            title = ax.title.get_window_extent()
            assert 0 <= title.x0 and title.x1 <= width and title.y1 <= height, ax.get_title()
        for i, a in enumerate(boxes):
            assert not any(a.overlaps(b) for b in boxes[i + 1:])
    finally:
        plt.close(fig)


def test_per_sheet_marks_say_what_happens_on_each_sheet():
    task = load_task(GEOMETRIC)
    wrench = [0.5, 4.0, 0.16]
    marks = sheet_marks(task, 'v2_on_floor', wrench, EPS)
    assert marks == {1: 'misses', -1: "no U'"}
    assert sheet_marks(task, 'bottom_on_floor', wrench, EPS)[1] == 'meets'
    fig, _ = render_figure(GEOMETRIC, wrench, EPS, ['v2_on_floor', 'bottom_on_floor'])
    try:
        found = titles(fig)
        assert "v2_on_floor: tau > 0  [misses U']" in found
        assert "v2_on_floor: tau < 0  [no U' here]" in found
        assert "bottom_on_floor: tau > 0  [meets U']" in found
    finally:
        plt.close(fig)


def test_per_sheet_marks_agree_with_the_classifier():
    """Meeting on some sheet (or at tau = 0) is meeting: the marks never contradict Task.classify."""
    task = load_task(GEOMETRIC)
    rng = np.random.default_rng(4)
    for _ in range(30):
        wrench = rng.normal(0, 2, 3) * [1, 1, 0.03]
        compatible = set(task.classify(wrench, EPS))
        for name in task.situation_names:
            marks = sheet_marks(task, name, wrench, EPS)
            if 'meets' in marks.values():
                assert name in compatible


def test_a_pure_push_shows_where_u_prime_lies():
    """tau = 0: U' is at infinity on both sheets; an arrow at the border points to it."""
    fig, _ = render_figure(GEOMETRIC, [0.5, 4.0, 0.0], EPS, ['bottom_on_floor'])
    try:
        for ax in sheet_axes(fig):
            notes = [c for c in ax.texts if "U' lies beyond" in c.get_text()]
            assert len(notes) == 1
            head = np.array(notes[0].xy)
            radius = ax.get_xlim()[1] / 1.08
            assert np.isclose(np.abs(head).max(), radius)   # at the clipped border
            assert head[0] < 0   # the dual point of (0.5, 4, ~0) is (-4, 0.5)/|tau|: far to the left
    finally:
        plt.close(fig)


def test_zero_width_domains_are_lines_and_small_u_prime_gets_a_zoom():
    fig, _ = render_figure(GEOMETRIC, [0.5, 4.0, 0.16], EPS, ['v2_on_floor'])
    try:
        ax = sheet_axes(fig)[0]
        thick = [line for line in ax.get_lines() if line.get_linewidth() == 2.5]
        assert thick, 'the zero-width domain of one vertex contact is drawn as a line'
        insets = [child for child in ax.child_axes]
        assert len(insets) == 1 and [t.get_text() for t in insets[0].texts] == ["zoom on U'"]
        label, inset = insets[0].texts[0].get_window_extent(), insets[0].get_window_extent()
        assert inset.y0 <= label.y0 and label.y1 <= inset.y1 + 1   # inside the inset, clear of the panel's title
        assert any(line.get_linewidth() == 2.5 for line in insets[0].get_lines())   # the domain, zoomed
        legend = [t.get_text() for t in fig.legends[0].get_texts()]
        assert any('zero width' in text for text in legend) and any("U' of wrench" in text for text in legend)
    finally:
        plt.close(fig)


def test_the_timeline_rows_trace_and_bars():
    names = ['free', 'a', 'ab']
    timeline = Timeline(names)
    t = np.arange(10) * 0.01
    flags = np.array([[1, 1, 1]] * 3 + [[0, 1, 1]] * 3 + [[0, 0, 0]] * 2 + [[0, 0, 1]] * 2, dtype=bool)
    minimal = np.array([[1, 0, 0]] * 3 + [[0, 1, 0]] * 3 + [[0, 0, 0]] * 2 + [[0, 0, 1]] * 2, dtype=bool)
    wrench = np.column_stack([t, 2 * t, 0.01 * t])
    timeline.add(t, flags, np.array([0] * 3 + [1] * 5 + [2] * 2), minimal, wrench)
    fig = timeline.figure('test')
    try:
        bars = fig.axes[1]
        labels = [tick.get_text() for tick in bars.get_yticklabels()]
        assert labels == ['estimate', *names, EMPTY]
        assert timeline.empty_intervals == [(0.06, 0.07)]
        assert timeline.minimal_intervals[1] == [(0.03, 0.05)]
        trace = fig.axes[0]
        assert [line.get_label() for line in trace.get_lines()] == ['fx (N)', 'fy (N)']
        assert fig.axes[2].get_lines()[0].get_label() == 'tau (N*m)'
        assert bars.get_xlabel().startswith('time from first sample')
    finally:
        plt.close(fig)


def test_the_timeline_keeps_a_bounded_trace():
    from contact_state_estimator.tools.timeline import TRACE_POINTS
    timeline = Timeline(['free'])
    n = 5 * TRACE_POINTS
    t = np.arange(n) * 1e-3
    timeline.add(t, np.ones((n, 1), dtype=bool), wrenches=np.zeros((n, 3)))
    assert TRACE_POINTS // 2 <= len(timeline._trace_t) <= TRACE_POINTS


def test_the_sweep_plot_has_a_log_axis_zero_based_y_and_the_recommendation():
    rows = [SweepRow(f, (0.06 * f, 0.06 * f, 0.0007 * f)) for f in (0.25, 0.5, 1, 2, 4)]
    for row, misses, total in zip(rows, (60, 20, 0, 0, 0), (5, 6, 7, 8, 9)):
        row.samples, row.misses, row.compatible_total = 100, misses, total * 100
    best, text = recommend(rows)
    assert best is rows[2] and 'zero misses' in text
    fig = sweep_figure(rows, 'sweep', best)
    try:
        ax = fig.axes[0]
        assert ax.get_xscale() == 'log' and ax.get_ylim()[0] == 0 and fig.axes[1].get_ylim()[0] == 0
        assert [t.get_text() for t in ax.get_xticklabels()] == ['0.25', '0.5', '1', '2', '4']
        assert any('recommended: 1' in t.get_text() for t in ax.texts)
    finally:
        plt.close(fig)
