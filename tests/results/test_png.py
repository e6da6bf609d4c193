"""The PNG writer of the plots (``orchestrate.results.png``), read back by Pillow: an independent
decoder (its own zlib inflate, chunk CRC checks and filter handling), so a wrong byte order, a bad
CRC, a missing filter byte or a transposed image fails. Pixel equality is exact (PNG is lossless)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from orchestrate.results.png import ImageShapeError, png_bytes, write_png


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (5, 1), (37, 53), (440, 770)])
def test_pillow_reads_back_every_pixel(tmp_path, shape):
    rng = np.random.default_rng(sum(shape))
    rgb = rng.integers(0, 256, (*shape, 3), dtype=np.uint8)
    path = write_png(tmp_path / "a.png", rgb, dpi=110)
    with Image.open(path) as im:
        im.load()               # decodes IDAT and checks every chunk's CRC
        assert im.mode == "RGB" and im.size == (shape[1], shape[0])
        assert np.array_equal(np.asarray(im), rgb)
        assert im.info["dpi"] == pytest.approx((110, 110), abs=0.01)   # pHYs rounds to whole pixels per metre


def test_a_view_of_an_rgba_buffer_is_written_as_its_rgb(tmp_path):
    rgba = np.random.default_rng(1).integers(0, 256, (20, 30, 4), dtype=np.uint8)
    path = write_png(tmp_path / "b.png", rgba[:, :, :3])       # non-contiguous, as plots.py hands it in
    with Image.open(path) as im:
        assert np.array_equal(np.asarray(im), rgba[:, :, :3])
        assert "dpi" not in im.info


@pytest.mark.parametrize("bad", [np.zeros((0, 4, 3), np.uint8), np.zeros((4, 0, 3), np.uint8),
                                 np.zeros((4, 4, 4), np.uint8), np.zeros((4, 4), np.uint8),
                                 np.zeros((4, 4, 3), np.float64), np.full((4, 4, 3), np.nan)])
def test_what_is_not_an_rgb_byte_image_is_refused(bad):
    with pytest.raises(ImageShapeError):
        png_bytes(bad)
