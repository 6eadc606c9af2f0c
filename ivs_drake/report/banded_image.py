"""A camera image in a figure, drawn on raster canvases in bands of rows.

For a raster canvas (PNG), matplotlib resamples an image through float copies of the whole
array (about 20 MB for one 640x480 RGBA frame, on top of what a rendered run holds). Drawn
band by band, each copy is a fraction of that. With nearest interpolation the picture is the
same, pixel for pixel, wherever the image is shown at its size or smaller, as in the run's
figures (each band's place is rounded to the canvas's pixels from the same transform);
magnified, a band's edge may fall one canvas pixel off. Vector formats (PDF, SVG) get the
image in one piece.
"""

from __future__ import annotations

import numpy as np
from matplotlib.image import AxesImage

#: The rows of one band (BandedImage).
BAND_ROWS = 64


class BandedImage(AxesImage):
    """An AxesImage that a raster renderer draws in bands of :data:`BAND_ROWS` rows."""

    def draw(self, renderer):
        image = self.get_array()
        if renderer.option_scale_image() or image is None or len(image) <= BAND_ROWS:
            return super().draw(renderer)  # a vector canvas, or one band anyway
        x0, x1, y0, y1 = self.get_extent()
        rows = len(image)
        for start in range(0, rows, BAND_ROWS):
            stop = min(start + BAND_ROWS, rows)
            band = AxesImage(self.axes, cmap=self.get_cmap(), norm=self.norm,
                             interpolation=self.get_interpolation(), origin=self.origin,
                             extent=(x0, x1, *_band_extent(y0, y1, start, stop, rows, self.origin)))
            band.set_data(image[start:stop])
            band.set_figure(self.figure)
            band.set_transform(self.get_transform())
            band.set_clip_box(self.get_clip_box())
            band.set_clip_path(self.get_clip_path())
            band.set_alpha(self.get_alpha())
            band.draw(renderer)
        self.stale = False
        return None


def _band_extent(y0: float, y1: float, start: int, stop: int, rows: int,
                 origin: str) -> tuple[float, float]:
    """(bottom, top) of the rows [start, stop) of an image of ``rows`` rows whose extent
    is (.., .., y0, y1) (matplotlib's bottom and top, in data units)."""
    if origin == "upper":  # row 0 at the top (y1)
        return y1 + (y0 - y1) * stop / rows, y1 + (y0 - y1) * start / rows
    return y0 + (y1 - y0) * start / rows, y0 + (y1 - y0) * stop / rows


def draw_image(ax, image, width_px: int, height_px: int, *, cmap=None, vmin=None,
               vmax=None) -> BandedImage:
    """Draw ``image`` (H, W) or (H, W, 3 | 4) in ``ax`` over the pixels' extent
    (0, width_px) x (height_px, 0), with nearest interpolation, as Axes.imshow would (cmap,
    vmin, vmax: its own), with the axes' limits on the image and equal aspect; returns the
    BandedImage."""
    artist = BandedImage(ax, interpolation="nearest", origin="upper",
                         extent=(0, width_px, height_px, 0), cmap=cmap)
    artist.set_data(np.asarray(image))
    if vmin is not None or vmax is not None:
        artist.set_clim(vmin, vmax)
    artist.set_clip_path(ax.patch)
    ax.add_image(artist)
    ax.set_aspect("equal")
    ax.set_xlim(0, width_px)
    ax.set_ylim(height_px, 0)
    return artist
