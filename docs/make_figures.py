"""Regenerate the pictures in docs/ (run from the repository root with the venv's Python)."""

import math

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from contact_state_estimator import load_task  # noqa: E402
from contact_state_estimator.tasks.geometric import arc_hull, reachable  # noqa: E402
from contact_state_estimator.tools.plot import render  # noqa: E402


def derivation(path: str) -> None:
    """The edge-vertex region: T's reachable set cut by the block's left edge."""
    rho, phi = 0.002, 0.02
    t = np.array([-0.04, -0.01])
    fig, ax = plt.subplots(figsize=(6, 5))
    block = np.array([[-0.04, -0.03], [0.04, -0.03], [0.04, 0.03], [-0.04, 0.03], [-0.04, -0.03]])
    ax.plot(block[:, 0], block[:, 1], 'k-', lw=1)
    ax.fill(block[:, 0], block[:, 1], color='C0', alpha=0.15)
    thetas = np.linspace(-phi, phi, 50)
    arc = np.array([[math.cos(a) * t[0] - math.sin(a) * t[1], math.sin(a) * t[0] + math.cos(a) * t[1]]
                    for a in thetas])
    ax.plot(arc[:, 0], arc[:, 1], 'C1-', lw=2, label=r'$R(\theta)\,T$, $|\theta|\leq\varphi$')
    hull = arc_hull(t, phi)
    ax.plot(hull[:, 0], hull[:, 1], 'C1o', ms=4, label='arc hull points (ends, tangent meet)')
    reach = np.asarray(reachable(t, rho, phi).exterior.coords)
    ax.fill(reach[:, 0], reach[:, 1], color='C1', alpha=0.25, label=r'hull $\oplus$ $[-\rho,\rho]^2$')
    task = load_task('config/tasks/block_in_corner.yaml')
    region = next(c for c in task.contacts if c.name == 't_left').region
    ax.plot(region[:, 0], region[:, 1], 'C3-', lw=4, label='derived region V on the left edge')
    ax.annotate('force on the block', (-0.0365, -0.01), (-0.04, -0.01), fontsize=7,
                arrowprops={'arrowstyle': '->', 'color': 'C3'})
    ax.set_xlim(-0.046, -0.034)
    ax.set_ylim(-0.016, -0.004)
    ax.set_aspect('equal')
    ax.legend(fontsize=7, loc='upper right')
    ax.set_title('edge-vertex contact t_left: the step vertex T on the block edge', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


if __name__ == '__main__':
    derivation('docs/images/edge_vertex_region.png')
    render('config/tasks/block_in_corner.yaml', 'docs/images/block_in_corner_dual.png',
           [0.5, 4.0, 0.16], [0.0625, 0.0625, 0.0007],
           ['v2_on_floor', 'bottom_on_floor', 'seated', 'left_edge_on_step_top'])
