"""Colour maps for recordings: a fixed, perceptually ordered scale for scalar fields (pressure).

The sequential map runs from dark violet through blue and green to yellow, sampled from nine anchor colours of
the viridis palette (van der Walt and Smith, matplotlib 2015) at equal steps and interpolated linearly in sRGB
between them. Between any two neighbouring anchors the lightness rises steadily, so the relative luminance
increases monotonically along the whole map (CIE L* from about 15 to 91) and the map stays readable in grey
and for the common colour-vision deficiencies. Values below the lower bound take the first colour, values above
the upper bound the last; NaN is shown in :data:`INVALID_COLOR` so that it stands out.

Series that share a plot take the colours of a qualitative palette (:func:`qualitative_colors`): the ten colours
of Tableau 10 (Stone, Tableau Software 2016), then further hues spaced by the golden angle.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SEQUENTIAL_ANCHORS", "INVALID_COLOR", "QUALITATIVE_PALETTE", "sample_colormap", "map_scalar_to_rgb",
           "relative_luminance", "qualitative_colors"]

# Anchor colours, sRGB 0-255, at fractions 0, 1/8, ..., 1 of the scale.
SEQUENTIAL_ANCHORS = np.array(
    [
        [0x44, 0x01, 0x54],
        [0x47, 0x2D, 0x7B],
        [0x3B, 0x52, 0x8B],
        [0x2C, 0x72, 0x8E],
        [0x21, 0x91, 0x8C],
        [0x28, 0xAE, 0x80],
        [0x5E, 0xC9, 0x62],
        [0xAD, 0xDC, 0x30],
        [0xFD, 0xE7, 0x25],
    ],
    dtype=np.float64,
)

INVALID_COLOR = np.array([255, 0, 255], dtype=np.uint8)  # magenta: not in the map, impossible to miss

_ANCHOR_FRACTIONS = np.linspace(0.0, 1.0, len(SEQUENTIAL_ANCHORS))

# Tableau 10, sRGB 0-255: blue, orange, green, red, purple, brown, pink, grey, olive, cyan.
QUALITATIVE_PALETTE = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
)
_GOLDEN_ANGLE = 137.50776405003785  # degrees


def sample_colormap(fraction: np.ndarray) -> np.ndarray:
    """Colours for fractions of the scale, clipped to [0, 1]; returns uint8 [..., 3]. NaN maps to INVALID_COLOR."""
    fraction = np.asarray(fraction, dtype=np.float64)
    invalid = np.isnan(fraction)
    f = np.clip(np.where(invalid, 0.0, fraction), 0.0, 1.0)
    rgb = np.stack([np.interp(f, _ANCHOR_FRACTIONS, SEQUENTIAL_ANCHORS[:, c]) for c in range(3)], axis=-1)
    out = np.rint(rgb).astype(np.uint8)
    out[invalid] = INVALID_COLOR
    return out


def map_scalar_to_rgb(values: np.ndarray, lower: float, upper: float) -> np.ndarray:
    """Colours for ``values`` on the fixed scale [lower, upper] (clipped at both ends); returns uint8 [N, 3]."""
    if not upper > lower:
        raise ValueError(f"colour scale needs upper > lower, got [{lower}, {upper}]")
    values = np.asarray(values, dtype=np.float64)
    return sample_colormap((values - lower) / (upper - lower))


def relative_luminance(rgb: np.ndarray) -> np.ndarray:
    """WCAG / Rec. 709 relative luminance Y in [0, 1] of sRGB colours given as 0-255 values, shape [..., 3]."""
    u = np.asarray(rgb, dtype=np.float64) / 255.0
    linear = np.where(u <= 0.04045, u / 12.92, ((u + 0.055) / 1.055) ** 2.4)
    return linear @ np.array([0.2126, 0.7152, 0.0722])


def qualitative_colors(count: int) -> list[tuple[int, int, int]]:
    """``count`` distinct colours for series in one plot: Tableau 10 in order, then hues spaced by the golden angle
    (saturation 0.65, value 0.9) for the eleventh and later."""
    colors = list(QUALITATIVE_PALETTE[:count])
    for k in range(len(colors), count):
        hue = ((k - len(QUALITATIVE_PALETTE)) * _GOLDEN_ANGLE + 15.0) % 360.0 / 60.0
        chroma = 0.9 * 0.65
        x = chroma * (1.0 - abs(hue % 2.0 - 1.0))
        r, g, b = [(chroma, x, 0), (x, chroma, 0), (0, chroma, x), (0, x, chroma), (x, 0, chroma), (chroma, 0, x)][
            int(hue) % 6]
        m = 0.9 - chroma
        colors.append(tuple(int(round(255 * (c + m))) for c in (r, g, b)))
    return colors
