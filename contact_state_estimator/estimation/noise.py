"""What a no-contact recording says about a sensor: offset, noise, drift, and whether it is noise at all.

For each planar axis the readings are fitted with a straight line in time:

- **drift** is the line's change over the window;
- the **residuals** are the readings minus the line;
- **noise** is the chosen quantile of ``|residual|`` (1.0: the largest);
- the proposed epsilon is ``margin x (noise + |drift|)``.

The offset (the bias) is the median of each raw component over the window.
A recording with contact in it is not noise: :func:`signal_warnings` flags
readings that wander far more than they jitter from one sample to the next
(white noise wanders about as much as it jitters), spikes or steps far
beyond the bulk of the residuals, trends far beyond the noise, and spreads
far beyond a given sensor resolution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.cones import FloatArray

AXES = ('fx', 'fy', 'tau')
UNITS = ('N', 'N', 'N*m')
#: Largest deviation over the 90th percentile of |residual| beyond which samples look like events.
SPIKE_RATIO = 8.0
#: 90th percentile of |residual| over the sample-to-sample jitter beyond which the readings wander
#: (structure, not noise: white noise gives about 1).
WANDER_RATIO = 3.0
#: |drift| over the noise (90th percentile) beyond which the drift looks like a push.
TREND_RATIO = 10.0
#: Largest deviation over a given epsilon beyond which the recording is not of a resting sensor.
RESOLUTION_RATIO = 10.0


@dataclass(frozen=True)
class AxisNoise:
    """Noise and drift of one planar axis."""

    noise: float        #: the chosen quantile of |residual from the linear trend|
    max_dev: float      #: the largest |residual|
    q90: float          #: the 90th percentile of |residual| (the bulk, for the checks)
    drift: float        #: change of the linear trend over the window
    jitter: float = 0.0  #: the 90th percentile of |x[i+1] - x[i]| / sqrt(2): the short-term noise

    def proposal(self, margin: float) -> float:
        """Proposed epsilon: ``margin x (noise + |drift|)`` (never exactly 0)."""
        return max(margin * (self.noise + abs(self.drift)), 1e-12)


def axis_noise(times: FloatArray, values: FloatArray, quantile: float) -> AxisNoise:
    """Noise and drift of one axis; ``times`` sorted, at least 2 samples."""
    span = float(times[-1] - times[0])
    if len(values) > 2 and span > 0:
        slope, intercept = np.polyfit(times - times[0], values, 1)
        residual = values - (slope * (times - times[0]) + intercept)
        drift = float(slope * span)
    else:
        residual, drift = values - np.median(values), 0.0
    dev = np.abs(residual)
    jitter = float(np.quantile(np.abs(np.diff(values)), 0.9) / np.sqrt(2)) if len(values) > 1 else 0.0
    return AxisNoise(float(np.quantile(dev, quantile)), float(dev.max()), float(np.quantile(dev, 0.9)), drift,
                     jitter)


def signal_warnings(noise: list[AxisNoise], resolution: tuple[float, ...] | None = None) -> list[str]:
    """Why the recording may not be of a resting sensor (empty when it looks like noise)."""
    out = []
    for axis, unit, n in zip(AXES, UNITS, noise):
        bulk = max(n.q90, 1e-12)
        if n.max_dev > SPIKE_RATIO * bulk and n.max_dev > 0:
            out.append(f'{axis}: the largest deviation ({n.max_dev:.4g} {unit}) is {n.max_dev / bulk:.0f}x '
                       f'the 90th percentile ({n.q90:.4g} {unit}): spikes or steps, as from a contact')
        if n.jitter > 0 and n.q90 > WANDER_RATIO * n.jitter:
            out.append(f'{axis}: the readings wander {n.q90 / n.jitter:.0f}x further than they jitter from '
                       f'sample to sample ({n.q90:.4g} against {n.jitter:.4g} {unit}): a contact or a moving '
                       'part, not noise')
        if abs(n.drift) > TREND_RATIO * bulk and n.drift != 0:
            out.append(f'{axis}: a trend of {n.drift:.4g} {unit} over the window, '
                       f'{abs(n.drift) / bulk:.0f}x the noise: a slow push, or a sensor still warming up')
        if resolution is not None:
            limit = resolution[AXES.index(axis)]
            if n.max_dev > RESOLUTION_RATIO * limit:
                out.append(f'{axis}: the spread ({n.max_dev:.4g} {unit}) is {n.max_dev / limit:.0f}x the '
                           f'given epsilon ({limit:.4g} {unit})')
    return out
