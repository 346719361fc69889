"""Regenerate the pictures in docs/images (``.venv/bin/python docs/make_figures.py [OUT_DIR]``).

- ``block_in_corner_dual.png``: ``contact_state_plot`` of four corner situations and one wrench;
- ``sequence_timeline.png``: the replay timeline of the shipped labelled recording, with poses;
- ``sequence_sweep.png``: ``contact_state_tune sweep`` of the same recording against its labels;
- ``payload_frames.png``: the frames and signs of payload compensation (docs/payload.md).
"""

from __future__ import annotations

from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
TASK = ROOT / 'config' / 'tasks' / 'block_in_corner.yaml'
PARAMS = ROOT / 'config' / 'params' / 'block_in_corner_mini45.yaml'
SEQUENCE = ROOT / 'config' / 'examples' / 'block_in_corner_sequence'
LABELS = ROOT / 'config' / 'examples' / 'block_in_corner_sequence_labels.csv'


def payload_frames(path: Path) -> None:
    """The frames of payload compensation, drawn in a vertical task plane (plane yz: gravity along -b).

    The pose frame W, the part P turned by its orientation, the sensor S turned by sensor_pose's yaw, and the
    payload's centre of mass c with its weight.
    """
    import math

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(7.5, 5.2), layout='constrained')

    def frame(origin, angle, name, colour, length=0.9):
        for k in (0, 1):
            d = np.array([math.cos(angle + k * math.pi / 2), math.sin(angle + k * math.pi / 2)])
            ax.annotate('', origin + length * d, origin, arrowprops={'arrowstyle': '-|>', 'color': colour, 'lw': 1.8})
            ax.text(*(origin + (length + 0.12) * d), f'{name}{"ₐ" if k == 0 else "ᵦ"}', color=colour, ha='center',
                    va='center', fontsize=11)
    w0 = np.array([0.0, 0.0])
    frame(w0, 0.0, 'W', 'k', 0.7)
    ax.text(0.1, -0.25, "W: the pose messages' frame\n(here plane yz: a = W's y, b = W's z)", fontsize=8)
    theta, yaw = math.radians(20), math.radians(-35)
    p0 = np.array([2.2, 1.2])
    corners = np.array([[-0.9, -0.5], [0.9, -0.5], [0.9, 0.5], [-0.9, 0.5]])
    rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    ax.fill(*(p0 + corners @ rot.T).T, color='C0', alpha=0.2)
    frame(p0, theta, 'P', 'C0')
    ax.text(*(p0 + rot @ [-0.85, -0.85]), 'P: the moving part (task frame),\nturned by the pose quaternion q',
            fontsize=8, color='C0')
    s0 = p0 + rot @ np.array([0.45, 0.25])
    frame(s0, theta + yaw, 'S', 'C3', 0.6)
    ax.text(*(s0 + [0.25, -0.65]), "S: the sensor, turned by\nsensor_pose's yaw in P", fontsize=8, color='C3')
    c = s0 + np.array([0.75, 0.55])
    ax.plot(*c, 'ko', ms=6)
    ax.text(c[0] + 0.1, c[1] + 0.05, 'c (payload.centre_of_mass,\nin S)', fontsize=8, ha='left')
    ax.annotate('', c + [0.0, -1.1], c, arrowprops={'arrowstyle': '-|>', 'color': 'C2', 'lw': 2.2})
    ax.text(c[0] + 0.08, c[1] - 1.0, 'm g\n(gravity: in W)', color='C2', fontsize=9)
    ax.text(-0.2, 3.05, 'the sensor reads of the payload:  f = m gₛ,  τ = c × f,   gₛ = (R(q) R_PS)ᵀ g\n'
            'each reading:  (raw − payload) − bias,  then the plane, the sign and the sensor pose', fontsize=9,
            family='monospace')
    ax.set_xlim(-0.6, 4.9)
    ax.set_ylim(-0.6, 3.4)
    ax.set_aspect('equal')
    ax.axis('off')
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(out: Path) -> int:
    """Write the pictures into ``out``; return the tools' combined exit code."""
    from contact_state_estimator.tools import replay, tune
    from contact_state_estimator.tools.plot import render

    out.mkdir(parents=True, exist_ok=True)
    render(str(TASK), str(out / 'block_in_corner_dual.png'), [0.5, 4.0, 0.16], [0.0625, 0.0625, 0.000665],
           ['v2_on_floor', 'bottom_on_floor', 'seated', 'left_edge_on_step_top'])
    common = ['--params-file', str(PARAMS), '--task', str(TASK), '--topic', '/wrench']
    code = replay.main([str(SEQUENCE), *common, '--pose-topic', '/pose', '--no-progress',
                        '--plot', str(out / 'sequence_timeline.png')])
    code |= tune.main(['sweep', str(SEQUENCE), str(LABELS), *common, '--plot', str(out / 'sequence_sweep.png')])
    payload_frames(out / 'payload_frames.png')
    return code


if __name__ == '__main__':
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / 'docs' / 'images'))
