"""Cluttered tables for the synthetic scenes: what lies under the cables on a real bench.

A plain table is one grey level with soft blotches. A real one is wood, a cutting mat, a
printed sheet, tape, stickers and labels, paper, shadows of things outside the picture. Each of
these is a thing a brightness threshold mistakes for a cable, so the learned segmenter is
trained on them and both segmenters are benchmarked on them.

A backdrop is a luminance image (grey levels around the table's level) and a colour tint (per
channel, mean 1), drawn with its own random generator so that a scene's cables come out the
same with or without one. The elements, each present at random:

* wood grain or a fabric weave (stripes bent by low-frequency noise);
* a printed pattern: a checkerboard, a grid of thin lines, dots or text-like rows of dashes;
* paper sheets and cardboard: large light or dark rotated rectangles with soft edges;
* coloured patches: stickers, tape, labels (polygons and ellipses of any colour);
* thin bright or dark lines (cut marks, tape edges, printed rules), thinner than the cables;
* small compact blobs (screws, washers, dust), no larger than a few cable widths;
* soft shadows of things outside the picture.

Sizes scale with the cable width (thin things) or the image size (large things).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

BACKDROPS = ("plain", "cluttered")


@dataclass(frozen=True)
class Backdrop:
    """A table under the cables: luminance and colour tint."""

    lum: np.ndarray  # H x W float32, grey levels
    tint: np.ndarray  # H x W x 3 float32, multiplies each channel (1 = grey)


def _smooth_noise(rng: np.random.Generator, h: int, w: int, cell_px: float) -> np.ndarray:
    """Zero-mean, unit-ish noise varying over ``cell_px`` pixels."""
    gh, gw = max(2, round(h / cell_px) + 2), max(2, round(w / cell_px) + 2)
    small = rng.standard_normal((gh, gw)).astype(np.float32)
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)


def _grain(rng: np.random.Generator, h: int, w: int, cable_w: float) -> np.ndarray:
    """Wood grain or a weave: stripes of period 1-6 cable widths, bent by smooth noise."""
    period = rng.uniform(1.0, 6.0) * cable_w
    ang = rng.uniform(0, math.pi)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    u = xx * math.cos(ang) + yy * math.sin(ang)
    warp = _smooth_noise(rng, h, w, rng.uniform(0.1, 0.4) * max(h, w))
    u = u + warp * np.float32(rng.uniform(0.5, 4.0) * period)
    stripes = np.sin(u * np.float32(2 * math.pi / period))
    if rng.random() < 0.5:  # a weave: two directions
        v = -xx * math.sin(ang) + yy * math.cos(ang)
        stripes = 0.5 * (stripes + np.sin(v * np.float32(2 * math.pi / period)))
    return stripes.astype(np.float32)


def _printed(rng: np.random.Generator, h: int, w: int, cable_w: float) -> np.ndarray:
    """A printed pattern in [-1, 1]-ish: checkerboard, thin grid, dots or rows of dashes."""
    out = np.zeros((h, w), np.float32)
    kind = rng.integers(0, 4)
    if kind == 0:
        cell = rng.uniform(1.5, 12.0) * cable_w
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        ang = rng.uniform(0, math.pi / 2)
        u = (xx * math.cos(ang) + yy * math.sin(ang)) / cell
        v = (-xx * math.sin(ang) + yy * math.cos(ang)) / cell
        out = ((np.floor(u) + np.floor(v)) % 2 * 2 - 1).astype(np.float32)
    elif kind == 1:
        step = rng.uniform(3.0, 15.0) * cable_w
        thick = max(1, round(rng.uniform(0.1, 0.35) * cable_w))
        off = rng.uniform(0, step, 2)
        for x in np.arange(off[0], w, step):
            cv2.line(out, (round(x), 0), (round(x), h - 1), 1.0, thick, cv2.LINE_AA)
        for y in np.arange(off[1], h, step):
            cv2.line(out, (0, round(y)), (w - 1, round(y)), 1.0, thick, cv2.LINE_AA)
    elif kind == 2:
        step = rng.uniform(2.0, 8.0) * cable_w
        r = max(1, round(rng.uniform(0.2, 0.45) * step))
        for y in np.arange(rng.uniform(0, step), h, step):
            for x in np.arange(rng.uniform(0, step), w, step):
                cv2.circle(out, (round(x), round(y)), r, 1.0, -1, cv2.LINE_AA)
    else:
        row = rng.uniform(1.0, 3.0) * cable_w
        glyph = max(1, round(rng.uniform(0.15, 0.4) * row))
        for y in np.arange(rng.uniform(0, row), h, row):
            x = rng.uniform(0, row)
            while x < w:
                length = rng.uniform(0.3, 1.5) * row
                if rng.random() < 0.8:
                    cv2.line(out, (round(x), round(y)), (round(x + length), round(y)), 1.0, glyph)
                x += length + rng.uniform(0.2, 1.0) * row
    return out


def _rotated_rect(mask: np.ndarray, centre, size, angle_deg: float, value: float) -> None:
    box = cv2.boxPoints((tuple(float(c) for c in centre), size, angle_deg))
    cv2.fillConvexPoly(mask, np.round(box).astype(np.int32), value, cv2.LINE_AA)


def cluttered_backdrop(
    rng: np.random.Generator, h: int, w: int, table: float, cable_w: float, cable_level: float
) -> Backdrop:
    """A random cluttered table of mean level about ``table`` for cables ``cable_w`` px wide
    whose grey level is ``cable_level`` (so some clutter is as bright or dark as a cable)."""
    lum = np.full((h, w), table, np.float32)
    tint = np.ones((h, w, 3), np.float32)
    contrast = abs(cable_level - table)
    big = float(min(h, w))

    lum += rng.uniform(2.0, 10.0) * _smooth_noise(rng, h, w, rng.uniform(0.05, 0.2) * big)
    if rng.random() < 0.5:
        lum += rng.uniform(0.05, 0.3) * contrast * _grain(rng, h, w, cable_w)
    if rng.random() < 0.45:
        pattern = _printed(rng, h, w, cable_w)
        region = np.zeros((h, w), np.float32)
        _rotated_rect(
            region,
            rng.uniform(0, 1, 2) * (w, h),
            tuple(rng.uniform(0.3, 1.2, 2) * (w, h)),
            rng.uniform(0, 180),
            1.0,
        )
        sign = 1.0 if rng.random() < 0.5 else -1.0
        lum += sign * rng.uniform(0.1, 0.6) * contrast * pattern * region

    for _ in range(rng.integers(0, 4)):  # paper sheets, cardboard
        sheet = np.zeros((h, w), np.float32)
        size = tuple(float(s) for s in rng.uniform(0.15, 0.6, 2) * big)
        _rotated_rect(sheet, rng.uniform(0, 1, 2) * (w, h), size, rng.uniform(0, 180), 1.0)
        sheet = cv2.GaussianBlur(sheet, (0, 0), max(0.5, rng.uniform(0.2, 1.0) * cable_w))
        level = rng.uniform(min(table, cable_level) - 20, max(table, cable_level) + 20)
        lum += sheet * (np.float32(level) - lum)
        if rng.random() < 0.5:
            colour = rng.uniform(0.75, 1.25, 3).astype(np.float32)
            tint += sheet[..., None] * (colour / colour.mean() - 1.0)

    for _ in range(rng.integers(0, 12)):  # stickers, tape, labels
        patch = np.zeros((h, w), np.float32)
        centre = rng.uniform(0, 1, 2) * (w, h)
        r = rng.uniform(1.5, 12.0) * cable_w
        if rng.random() < 0.5:
            axes = (max(1, round(r)), max(1, round(r * rng.uniform(0.3, 1.0))))
            c = (round(centre[0]), round(centre[1]))
            cv2.ellipse(patch, c, axes, rng.uniform(0, 180), 0, 360, 1.0, -1, cv2.LINE_AA)
        else:
            n = rng.integers(3, 7)
            ang = np.sort(rng.uniform(0, 2 * math.pi, n))
            rad = r * rng.uniform(0.5, 1.0, n)
            pts = np.stack([centre[0] + rad * np.cos(ang), centre[1] + rad * np.sin(ang)], 1)
            cv2.fillPoly(patch, [np.round(pts).astype(np.int32)], 1.0, cv2.LINE_AA)
        lum += patch * (np.float32(rng.uniform(0, 255)) - lum)
        colour = rng.uniform(0.4, 1.6, 3).astype(np.float32)
        tint += patch[..., None] * (colour / colour.mean() - 1.0)

    for _ in range(rng.integers(0, 10)):  # thin lines, thinner than a cable
        line = np.zeros((h, w), np.float32)
        p0 = rng.uniform(0, 1, 2) * (w, h)
        ang = rng.uniform(0, 2 * math.pi)
        length = rng.uniform(0.1, 1.0) * max(h, w)
        p1 = p0 + length * np.array([math.cos(ang), math.sin(ang)])
        thick = max(1, round(rng.uniform(0.08, 0.4) * cable_w))
        if rng.random() < 0.3:  # a gentle arc
            mid = (p0 + p1) / 2 + rng.normal(0, 0.1 * length, 2)
            t = np.linspace(0, 1, 40)[:, None]
            pts = (1 - t) ** 2 * p0 + 2 * t * (1 - t) * mid + t**2 * p1
            cv2.polylines(line, [np.round(pts).astype(np.int32)], False, 1.0, thick, cv2.LINE_AA)
        else:
            a, b = tuple(np.round(p0).astype(int)), tuple(np.round(p1).astype(int))
            cv2.line(line, a, b, 1.0, thick, cv2.LINE_AA)
        level = cable_level if rng.random() < 0.6 else rng.uniform(0, 255)
        lum += line * np.float32(rng.uniform(0.5, 1.0)) * (np.float32(level) - lum)

    for _ in range(rng.integers(0, 15)):  # screws, washers, dust
        r = max(1, round(rng.uniform(0.3, 1.5) * cable_w))
        c = tuple(int(v) for v in rng.uniform(0, 1, 2) * (w, h))
        cv2.circle(lum, c, r, float(rng.uniform(0, 255)), -1, cv2.LINE_AA)

    if rng.random() < 0.4:  # shadows of things outside the picture
        shade = np.zeros((h, w), np.float32)
        size = tuple(float(s) for s in rng.uniform(0.2, 0.8, 2) * big)
        _rotated_rect(shade, rng.uniform(0, 1, 2) * (w, h), size, rng.uniform(0, 180), 1.0)
        shade = cv2.GaussianBlur(shade, (0, 0), rng.uniform(0.02, 0.1) * big)
        lum *= 1.0 - np.float32(rng.uniform(0.2, 0.5)) * shade

    return Backdrop(lum=np.clip(lum, 0, 255).astype(np.float32), tint=tint)
