"""Reading user images: every failure becomes an InputImageError with a one-line reason.

Accepts 8- and 16-bit images, greyscale, RGB and RGBA; returns 8-bit RGB. Rejects what cannot be
traced: missing, empty or undecodable files, images smaller than ``MIN_SIDE_PX`` on a side, and
images larger than ``MAX_PIXELS`` (a guard against decompression bombs and hours of work).
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
from collections.abc import Iterator
from pathlib import Path

MIN_SIDE_PX = 64
MAX_PIXELS = 8192 * 8192
# OpenCV checks an image's size from its header, before allocating it, against this limit;
# it reads the variable once, at its first decode.
os.environ.setdefault("OPENCV_IO_MAX_IMAGE_PIXELS", str(MAX_PIXELS))

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from app.errors import InputImageError  # noqa: E402

logger = logging.getLogger(__name__)


@contextlib.contextmanager
def _native_stderr_silenced() -> Iterator[None]:
    """Keep the image libraries' own messages (libpng's "input buffer is incomplete", ...)
    off the terminal: the failure reaches the user once, as our one-line error."""
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        yield
        return
    sys.stderr.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


def to_rgb8(image: np.ndarray, source: str = "image") -> np.ndarray:
    """Convert a decoded array (H x W, H x W x 1/3/4; uint8/uint16/float) to H x W x 3 uint8 RGB.

    Colour arrays are taken to be in RGB(A) order.
    """
    if not isinstance(image, np.ndarray) or image.ndim not in (2, 3):
        raise InputImageError(f"{source}: expected a 2-D or 3-D pixel array")
    if image.ndim == 3 and image.shape[2] not in (1, 3, 4):
        raise InputImageError(f"{source}: {image.shape[2]} channels; expected 1, 3 or 4")
    h, w = image.shape[:2]
    if min(h, w) < MIN_SIDE_PX:
        raise InputImageError(
            f"{source}: image is {w}x{h} px; at least {MIN_SIDE_PX} px per side is needed"
        )
    if h * w > MAX_PIXELS:
        raise InputImageError(f"{source}: image is {w}x{h} px; at most {MAX_PIXELS} pixels")
    if image.dtype == np.uint8:
        img8 = image
    elif image.dtype == np.uint16:
        img8 = (image.astype(np.float32) / 257.0 + 0.5).astype(np.uint8)
    elif np.issubdtype(image.dtype, np.floating):
        if not np.all(np.isfinite(image)):
            raise InputImageError(f"{source}: image holds NaN or infinite values")
        hi = 1.0 if float(image.max(initial=0.0)) <= 1.0 else 255.0
        img8 = np.clip(image.astype(np.float32) * (255.0 / hi) + 0.5, 0, 255).astype(np.uint8)
    else:
        raise InputImageError(f"{source}: unsupported pixel type {image.dtype}")
    if img8.ndim == 2:
        return np.repeat(img8[:, :, None], 3, axis=2)
    if img8.shape[2] == 1:
        return np.repeat(img8, 3, axis=2)
    if img8.shape[2] == 4:
        return np.ascontiguousarray(img8[:, :, :3])
    return np.ascontiguousarray(img8)


def load_image(path: str | Path) -> np.ndarray:
    """Read an image file as H x W x 3 uint8 RGB, or raise InputImageError saying why not."""
    p = Path(path)
    if not p.exists():
        raise InputImageError(f"{p}: no such file")
    if not p.is_file():
        raise InputImageError(f"{p}: not a file")
    size = p.stat().st_size
    if size == 0:
        raise InputImageError(f"{p}: file is empty")
    try:
        data = np.fromfile(str(p), dtype=np.uint8)
    except OSError as exc:
        raise InputImageError(f"{p}: cannot read file ({exc.strerror})") from exc
    try:
        with _native_stderr_silenced():
            decoded = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
    except cv2.error as exc:
        if "CV_IO_MAX_IMAGE_PIXELS" in str(exc):
            raise InputImageError(f"{p}: image is larger than {MAX_PIXELS} pixels") from exc
        raise InputImageError(f"{p}: not a readable image ({exc.err.strip()})") from exc
    if decoded is None:
        raise InputImageError(f"{p}: not an image OpenCV can decode")
    if decoded.ndim == 3 and decoded.shape[2] == 3:
        decoded = cv2.cvtColor(decoded, cv2.COLOR_BGR2RGB)
    elif decoded.ndim == 3 and decoded.shape[2] == 4:
        decoded = cv2.cvtColor(decoded, cv2.COLOR_BGRA2RGBA)
    logger.debug("read %s: %s %s", p, decoded.shape, decoded.dtype)
    return to_rgb8(decoded, source=str(p))
