"""A camera image drawn in bands of rows on raster canvases is the picture matplotlib's own
imshow draws, pixel for pixel, and vector files still hold it in one piece."""

import io

import matplotlib.image as mpimg
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ivs_drake.report.banded_image import BAND_ROWS, draw_image

W, H = 640, 480


def _figure(image, banded: bool, size, fmt: str, dpi: int, **kwargs) -> bytes:
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    if banded:
        draw_image(ax, image, W, H, **kwargs)
    else:  # the reference: one imshow of the whole image
        ax.imshow(image, extent=(0, W, H, 0), interpolation="nearest", **kwargs)
        ax.set_xlim(0, W)
        ax.set_ylim(H, 0)
    ax.plot([10, 600], [20, 400], "r-")
    out = io.BytesIO()
    fig.savefig(out, format=fmt, dpi=dpi)
    return out.getvalue()


@pytest.fixture(scope="module")
def images():
    rng = np.random.default_rng(3)
    rgba = rng.integers(0, 256, (H, W, 4), dtype=np.uint8)
    rgba[..., 3] = 255
    return {"rgba": (rgba, {}),
            "gray": (rng.integers(0, 256, (H, W), dtype=np.uint8),
                     {"cmap": "gray", "vmin": 0, "vmax": 255})}


@pytest.mark.parametrize("kind", ["rgba", "gray"])
@pytest.mark.parametrize("size, dpi", [((7.0, 5.6), 110), ((3.5, 2.8), 300), ((6.0, 4.5), 97)])
def test_the_banded_png_is_imshows_picture(images, kind, size, dpi):
    image, kwargs = images[kind]
    assert H > 2 * BAND_ROWS  # several bands
    reference = mpimg.imread(io.BytesIO(_figure(image, False, size, "png", dpi, **kwargs)))
    banded = mpimg.imread(io.BytesIO(_figure(image, True, size, "png", dpi, **kwargs)))
    assert banded.shape == reference.shape
    np.testing.assert_array_equal(banded, reference)


def test_a_pdf_holds_the_image_in_one_piece(images):
    pdf = _figure(images["rgba"][0], True, (7.0, 5.6), "pdf", 110)
    assert pdf.count(b"/Subtype /Image") == 1


def test_unknown_arguments_are_refused(images):
    fig = Figure()
    with pytest.raises(TypeError, match="interpolation"):
        draw_image(fig.add_subplot(), images["rgba"][0], W, H, interpolation="bilinear")
