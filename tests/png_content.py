"""Content checks of written PNG figures (decoded with matplotlib.image), for the figure tests.

A PNG header and a file size say only that *something* was saved; a figure whose lines were never drawn (empty
data, NaN data, lines drawn outside the axis limits, a figure closed before saving) still passes such a check.
:func:`assert_png_plot` decodes the file and checks the image itself:

* it is not blank: at least ``min_ink`` (fraction) of its pixels differ from the background;
* coloured curves are drawn: at least ``min_colour_px`` pixels are strongly coloured (RGB spread > 0.3; axes,
  ticks and text are black or grey, so only plotted data makes these);
* optionally, every given line colour (``colours``, any matplotlib colour spec, e.g. the ``get_color()`` of the
  Line2D objects of the returned Figure) covers at least ``min_line_px`` pixels (within 0.08 per channel).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["assert_png_plot", "png_pixels"]


def png_pixels(path: str | Path) -> np.ndarray:
    """The decoded image (h, w, 3) RGB in [0, 1] (alpha dropped)."""
    import matplotlib.image as mpimg

    img = np.asarray(mpimg.imread(str(path)), dtype=float)
    assert img.ndim == 3 and img.shape[2] in (3, 4), f"{path}: not an RGB(A) image, shape {img.shape}"
    return img[:, :, :3]


def assert_png_plot(path: str | Path, *, colours=(), min_ink: float = 0.01, min_colour_px: int = 200,
                    min_line_px: int = 30, min_size: tuple[int, int] = (200, 200)) -> np.ndarray:
    """Assert that the PNG at ``path`` holds a drawn plot (module docstring). Returns the pixels (h, w, 3)."""
    from matplotlib.colors import to_rgb

    px = png_pixels(path)
    h, w, _ = px.shape
    assert h >= min_size[0] and w >= min_size[1], f"{path}: image {w} x {h} px is too small for a figure"
    flat = px.reshape(-1, 3)
    # background: the most frequent colour (white for the project's figures)
    vals, counts = np.unique(np.round(flat * 255).astype(np.int32), axis=0, return_counts=True)
    bg = vals[np.argmax(counts)] / 255.0
    ink = np.abs(flat - bg).max(axis=1) > 0.05
    assert ink.mean() >= min_ink, f"{path}: blank image ({100 * ink.mean():.2f} % of the pixels drawn)"
    spread = flat.max(axis=1) - flat.min(axis=1)
    n_col = int((spread > 0.3).sum())
    assert n_col >= min_colour_px, f"{path}: no coloured curves ({n_col} coloured pixels < {min_colour_px})"
    for c in colours:
        rgb = np.asarray(to_rgb(c))
        n = int((np.abs(flat - rgb).max(axis=1) < 0.08).sum())
        assert n >= min_line_px, f"{path}: line colour {c} covers only {n} pixels (< {min_line_px})"
    return px
