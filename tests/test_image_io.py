"""Reading user images (app/image_io.py): what is accepted, how it is converted, what is refused.

Every refusal must be an InputImageError whose message names the file and fits on one line,
because the CLI prints it as the user's only explanation.
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import textwrap
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.errors import InputImageError, TraceError
from app.image_io import MAX_PIXELS, MIN_SIDE_PX, load_image, to_rgb8

REPO_ROOT = Path(__file__).resolve().parent.parent


def gradient_bgr(h: int = 90, w: int = 120) -> np.ndarray:
    """An image whose three channels all differ and vary, so any channel mix-up shows."""
    yy, xx = np.mgrid[0:h, 0:w]
    b = (xx * 255 // max(1, w - 1)).astype(np.uint8)
    g = (yy * 255 // max(1, h - 1)).astype(np.uint8)
    r = ((xx + yy) % 256).astype(np.uint8)
    return np.dstack([b, g, r])


def write(path: Path, image: np.ndarray) -> Path:
    assert cv2.imwrite(str(path), image), f"test setup: could not write {path}"
    return path


def assert_refused(path: Path, *words: str) -> str:
    """load_image(path) raises InputImageError, one line, naming the file (and ``words``)."""
    with pytest.raises(InputImageError) as info:
        load_image(path)
    msg = str(info.value)
    assert str(path) in msg, msg
    assert "\n" not in msg and "\r" not in msg, msg
    for word in words:
        assert word in msg, msg
    assert isinstance(info.value, TraceError)  # what the CLI turns into one line
    return msg


# ---------------------------------------------------------------------------------------------
# Files that are not images
# ---------------------------------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    assert_refused(tmp_path / "nope.png", "no such file")


def test_directory(tmp_path: Path) -> None:
    folder = tmp_path / "scene.png"
    folder.mkdir()
    assert_refused(folder, "not a file")


def test_zero_byte_file(tmp_path: Path) -> None:
    empty = tmp_path / "empty.png"
    empty.write_bytes(b"")
    assert_refused(empty, "empty")


def test_text_file_renamed_png(tmp_path: Path) -> None:
    fake = tmp_path / "notes.png"
    fake.write_text("this is not a picture\n" * 20, encoding="utf-8")
    assert_refused(fake)


@pytest.mark.parametrize("keep", [0.5, 0.05])
def test_truncated_png(tmp_path: Path, keep: float) -> None:
    good = write(tmp_path / "good.png", gradient_bgr(200, 300))
    data = good.read_bytes()
    cut = tmp_path / "cut.png"
    cut.write_bytes(data[: int(len(data) * keep)])
    assert_refused(cut)


def test_truncated_jpeg(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    good = write(tmp_path / "good.jpg", rng.integers(0, 256, (200, 300, 3), dtype=np.uint8))
    data = good.read_bytes()
    cut = tmp_path / "cut.jpg"
    cut.write_bytes(data[: len(data) // 3])
    # Either refused with a proper message, or decoded (libjpeg pads the missing rows);
    # never any other exception.
    try:
        rgb = load_image(cut)
    except InputImageError as exc:
        assert str(cut) in str(exc) and "\n" not in str(exc)
    else:
        assert rgb.shape == (200, 300, 3) and rgb.dtype == np.uint8


def test_accepts_str_and_path(tmp_path: Path) -> None:
    p = write(tmp_path / "a.png", gradient_bgr())
    assert np.array_equal(load_image(str(p)), load_image(p))


# ---------------------------------------------------------------------------------------------
# Channel order and pixel formats
# ---------------------------------------------------------------------------------------------


def test_pure_red_bgr_file_loads_as_red_rgb(tmp_path: Path) -> None:
    red_bgr = np.zeros((80, 100, 3), np.uint8)
    red_bgr[:, :, 2] = 255  # OpenCV writes BGR: channel 2 is red
    rgb = load_image(write(tmp_path / "red.png", red_bgr))
    assert rgb.shape == (80, 100, 3) and rgb.dtype == np.uint8
    assert np.all(rgb[:, :, 0] == 255)
    assert np.all(rgb[:, :, 1:] == 0)


def test_colour_png_is_rgb_of_the_file(tmp_path: Path) -> None:
    bgr = gradient_bgr()
    rgb = load_image(write(tmp_path / "g.png", bgr))
    assert np.array_equal(rgb, bgr[:, :, ::-1])
    assert rgb.flags["C_CONTIGUOUS"]


def test_grayscale_png(tmp_path: Path) -> None:
    gray = gradient_bgr()[:, :, 0]
    rgb = load_image(write(tmp_path / "gray.png", gray))
    assert rgb.shape == (*gray.shape, 3) and rgb.dtype == np.uint8
    for c in range(3):
        assert np.array_equal(rgb[:, :, c], gray)


def test_16bit_colour_png(tmp_path: Path) -> None:
    bgr8 = gradient_bgr()
    bgr16 = bgr8.astype(np.uint16) * 257  # full-range 16-bit version of the same picture
    p = write(tmp_path / "deep.png", bgr16)
    assert cv2.imread(str(p), cv2.IMREAD_UNCHANGED).dtype == np.uint16  # really 16-bit
    rgb = load_image(p)
    assert rgb.dtype == np.uint8
    assert np.array_equal(rgb, bgr8[:, :, ::-1])


def test_16bit_grayscale_png_scales_full_range(tmp_path: Path) -> None:
    gray16 = np.zeros((70, 256), np.uint16)
    gray16[:, :] = np.linspace(0, 65535, 256).astype(np.uint16)
    rgb = load_image(write(tmp_path / "deep_gray.png", gray16))
    assert rgb.shape == (70, 256, 3) and rgb.dtype == np.uint8
    row = rgb[0, :, 0].astype(int)
    assert row[0] == 0 and row[-1] == 255
    assert np.all(np.diff(row) >= 0)  # monotone
    assert np.max(np.abs(row - np.arange(256))) <= 1  # 16 -> 8 bit is a scale, not a clip


def test_rgba_png_drops_alpha_keeps_colour_order(tmp_path: Path) -> None:
    bgr = gradient_bgr()
    alpha = np.full(bgr.shape[:2], 77, np.uint8)  # a non-opaque alpha must not leak into RGB
    rgb = load_image(write(tmp_path / "rgba.png", np.dstack([bgr, alpha])))
    assert rgb.shape == (*bgr.shape[:2], 3)
    assert np.array_equal(rgb, bgr[:, :, ::-1])


def test_rgba_red(tmp_path: Path) -> None:
    bgra = np.zeros((70, 70, 4), np.uint8)
    bgra[:, :, 2] = 255
    bgra[:, :, 3] = 255
    rgb = load_image(write(tmp_path / "red_rgba.png", bgra))
    assert np.all(rgb == np.array([255, 0, 0], np.uint8))


def test_jpeg_loads(tmp_path: Path) -> None:
    bgr = np.zeros((100, 120, 3), np.uint8)
    bgr[:, :, 2] = 230
    rgb = load_image(write(tmp_path / "red.jpg", bgr))
    assert rgb.shape == (100, 120, 3)
    assert rgb[..., 0].mean() > 200 and rgb[..., 1:].mean() < 30


# ---------------------------------------------------------------------------------------------
# Sizes
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("shape", [(32, 32), (63, 200), (200, 63), (1, 1000)])
def test_tiny_image_refused(tmp_path: Path, shape: tuple[int, int]) -> None:
    p = write(tmp_path / "tiny.png", np.full((*shape, 3), 128, np.uint8))
    msg = assert_refused(p)
    assert str(MIN_SIDE_PX) in msg  # says what is needed


def test_smallest_allowed_image(tmp_path: Path) -> None:
    p = write(tmp_path / "small.png", np.full((MIN_SIDE_PX, MIN_SIDE_PX, 3), 9, np.uint8))
    assert load_image(p).shape == (MIN_SIDE_PX, MIN_SIDE_PX, 3)


def _write_big_png(path: Path, width: int, height: int) -> None:
    """A valid all-black 8-bit RGB PNG, compressed row by row (no full-size buffer here)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(kind + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    comp = zlib.compressobj(9)
    row = b"\x00" * (1 + 3 * width)
    idat = b"".join(comp.compress(row) for _ in range(height)) + comp.flush()
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")
    )


def test_oversized_image_refused(tmp_path: Path) -> None:
    big = tmp_path / "big.png"
    _write_big_png(big, 9000, 8000)  # 72 Mpx > MAX_PIXELS, about 200 kB on disk
    assert MAX_PIXELS < 9000 * 8000
    # Refused from the header's size, before decoding (OpenCV's limit is set to ours).
    assert_refused(big, str(MAX_PIXELS), "pixels")


def test_header_claiming_a_gigapixel_is_refused(tmp_path: Path) -> None:
    big = tmp_path / "bomb.png"
    _write_big_png(big, 40000, 1)  # fix the header afterwards: 40000 x 40000 claimed
    data = bytearray(big.read_bytes())
    ihdr = struct.pack(">IIBBBBB", 40000, 40000, 8, 2, 0, 0, 0)
    data[16:29] = ihdr
    data[29:33] = struct.pack(">I", zlib.crc32(b"IHDR" + ihdr) & 0xFFFFFFFF)
    big.write_bytes(bytes(data))
    assert_refused(big)


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")
def test_oversized_image_refused_before_decoding(tmp_path: Path) -> None:
    big = tmp_path / "big.png"
    _write_big_png(big, 9000, 8000)
    # Peak resident memory from /proc (VmHWM belongs to the new process image; ru_maxrss
    # would inherit the parent's peak across fork + exec).
    probe = textwrap.dedent(
        f"""
        from app.errors import InputImageError
        from app.image_io import load_image

        def peak_kb():
            with open("/proc/self/status") as f:
                return next(int(l.split()[1]) for l in f if l.startswith("VmHWM:"))

        before = peak_kb()
        try:
            load_image({str(big)!r})
        except InputImageError:
            pass
        print((peak_kb() - before) // 1024)
        """
    )
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, env=env
    )
    assert out.returncode == 0, out.stderr
    grown_mb = int(out.stdout.strip().splitlines()[-1])
    assert grown_mb < 100, f"peak memory grew by {grown_mb} MB while refusing the image"


# ---------------------------------------------------------------------------------------------
# to_rgb8 on arrays
# ---------------------------------------------------------------------------------------------


def test_one_channel_array() -> None:
    one = gradient_bgr()[:, :, :1]
    rgb = to_rgb8(one, "one.png")
    assert rgb.shape == (*one.shape[:2], 3)
    assert all(np.array_equal(rgb[:, :, c], one[:, :, 0]) for c in range(3))


def test_rgb_array_is_kept_as_is() -> None:
    rgb_in = gradient_bgr()
    assert np.array_equal(to_rgb8(rgb_in), rgb_in)


def test_float_unit_range_scaled_to_255() -> None:
    img = np.zeros((64, 80, 3), np.float32)
    img[:, :40] = 1.0
    img[:, 40:] = 0.5
    rgb = to_rgb8(img, "f.tiff")
    assert rgb.dtype == np.uint8
    assert np.all(rgb[:, :40] == 255)
    assert np.all(np.abs(rgb[:, 40:].astype(int) - 128) <= 1)


def test_float_in_0_255_kept_and_clipped() -> None:
    img = np.full((64, 64), 200.0, np.float64)
    img[0, 0] = -10.0
    img[0, 1] = 300.0
    rgb = to_rgb8(img, "f.exr")
    assert rgb.shape == (64, 64, 3)
    assert rgb[5, 5, 0] == 200
    assert rgb[0, 0, 0] == 0 and rgb[0, 1, 0] == 255


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_float_nan_or_inf_refused(bad: float) -> None:
    img = np.full((64, 64, 3), 0.5, np.float32)
    img[10, 10, 1] = bad
    with pytest.raises(InputImageError) as info:
        to_rgb8(img, "weird.tiff")
    msg = str(info.value)
    assert "weird.tiff" in msg and "\n" not in msg
    assert "NaN" in msg or "infinite" in msg


@pytest.mark.parametrize(
    "array",
    [
        np.zeros((100, 100, 2), np.uint8),  # grey + alpha is not a format we promise
        np.zeros((100, 100, 5), np.uint8),
        np.zeros((100,), np.uint8),
        np.zeros((4, 100, 100, 3), np.uint8),
        np.zeros((100, 100, 3), np.int32),
        np.zeros((100, 100), bool),
        np.zeros((100, 100, 3), np.complex64),
        np.zeros((10, 100, 3), np.uint8),  # too small
    ],
    ids=["2ch", "5ch", "1d", "4d", "int32", "bool", "complex", "tiny"],
)
def test_unusable_arrays_refused(array: np.ndarray) -> None:
    with pytest.raises(InputImageError) as info:
        to_rgb8(array, "arr.png")
    assert "arr.png" in str(info.value) and "\n" not in str(info.value)


def test_non_array_refused() -> None:
    with pytest.raises(InputImageError):
        to_rgb8([[1, 2], [3, 4]], "list")  # type: ignore[arg-type]
