"""An RGB image (rows x columns x 3, uint8) as a PNG file, with the standard library's zlib.

    write_png(path, rgb, dpi=110)

The file is what ISO/IEC 15948 (PNG) calls an 8-bit truecolour image without alpha: IHDR, pHYs (the
resolution), one IDAT of the rows each with filter type 0 (none), IEND. The plots are opaque and flat-coloured,
where the per-row adaptive filters that Pillow always tries (and matplotlib's ``imsave``, which also
adds an alpha channel) make the file no smaller (~1 %) and cost three times the encoding time
(``benchmarks/bench_plot_cost.py``).
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

from orchestrate.errors import UsageError
from orchestrate.textfile import atomic_write_file

__all__ = ["write_png", "png_bytes", "PNG_SIGNATURE", "ImageShapeError"]

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_INCH = 0.0254      # m


class ImageShapeError(UsageError):
    """An array that is not an image :func:`png_bytes` writes (rows x columns x 3, uint8, non-empty)."""


def _chunk(tag: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))


def png_bytes(rgb: np.ndarray, dpi: float | None = None, level: int = 1) -> bytes:
    """The PNG file of ``rgb``.

    Parameters
    ----------
    rgb : ndarray
        rows x columns x 3, dtype uint8 (red, green, blue).
    dpi : float or None
        Resolution recorded in the pHYs chunk (pixels per inch); None records none.
    level : int
        zlib compression level (0-9): 1 encodes fastest, the plots' flat colours compress well at any level.

    Returns
    -------
    bytes
        The whole file.
    """
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8 or rgb.shape[0] == 0 or rgb.shape[1] == 0:
        raise ImageShapeError(f"write_png takes a non-empty rows x columns x 3 uint8 array, not {rgb.dtype} {rgb.shape}")
    h, w, _ = rgb.shape
    rows = np.zeros((h, 1 + 3 * w), dtype=np.uint8)        # each row: filter byte 0, then its pixels
    rows[:, 1:] = rgb.reshape(h, 3 * w)
    parts = [PNG_SIGNATURE, _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))]
    if dpi is not None:
        ppm = round(dpi / _INCH)
        parts.append(_chunk(b"pHYs", struct.pack(">IIB", ppm, ppm, 1)))
    parts += [_chunk(b"IDAT", zlib.compress(rows.tobytes(), level)), _chunk(b"IEND", b"")]
    return b"".join(parts)


def write_png(path: str | Path, rgb: np.ndarray, dpi: float | None = None, level: int = 1) -> Path:
    """Write :func:`png_bytes` of ``rgb`` to ``path`` (under a temporary name, then renamed).

    Parameters
    ----------
    path : str or Path
        The file.
    rgb, dpi, level
        As for :func:`png_bytes`.

    Returns
    -------
    Path
        ``path``.
    """
    data = png_bytes(rgb, dpi, level)
    return atomic_write_file(Path(path), lambda tmp: tmp.write_bytes(data))
