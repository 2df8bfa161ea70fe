"""The overlay picture: the image with each cable in its own colour, hubs outlined, connectors
numbered, a marker where each trace stopped (a ring at a connector, a cross elsewhere), the
divergence points (an orange diamond for a tangential crossing, a magenta ring for a cluster),
the foreground objects (yellow and black outlines, thicker and labelled with the traces they
hide where they hide some) and the divergence points' plans: a Divergence Push as a cyan arrow
along its path from the start dot, a Cluster Dilation as a cyan cross at p* with a ring of its
clearance, the cable that no trace covers in red dashes, a small white square where a second try
was kept (app/perception/second_tries.py), and optionally the ridges of the Cable Distance
Transform in green."""

from __future__ import annotations

import colorsys

import cv2
import numpy as np

from app.perception.divergence import DivergenceKind
from app.perception.motion_plans import DilationPlan, PushPlan
from app.perception.pipeline import PerceptionResult
from app.perception.types import StopReason


def palette(n: int) -> list[tuple[int, int, int]]:
    """``n`` well-separated, saturated RGB colours."""
    golden = 0.618033988749895
    return [
        tuple(int(255 * c) for c in colorsys.hsv_to_rgb((0.05 + i * golden) % 1.0, 0.85, 1.0))
        for i in range(n)
    ]


PLAN_COLOUR = (0, 230, 255)
RIDGE_COLOUR = (60, 255, 120)
# cable that no trace covers: red dashes along it
UNTRACED_COLOUR = (255, 40, 40)
# Objects are outlined in yellow with a black core line, which tells them from the traces
# whatever palette() gives (its sixth colour is a yellow-orange); an object that hides a cable
# is drawn thicker and labelled with the traces it hides.
OBJECT_COLOUR = (255, 235, 0)


def _draw_objects(out: np.ndarray, result: PerceptionResult, unit: float) -> None:
    font = cv2.FONT_HERSHEY_SIMPLEX
    for obj in result.objects:
        pts = np.round(obj.polygon).astype(np.int32).reshape(-1, 1, 2)
        hides = obj.hides_any_cable
        line = max(2, int(round((3.0 if hides else 1.5) * unit)))
        cv2.polylines(out, [pts], True, OBJECT_COLOUR, line + 2, cv2.LINE_AA)
        cv2.polylines(out, [pts], True, (0, 0, 0), max(1, line // 2), cv2.LINE_AA)
        label = f"obj {obj.id}"
        if obj.occludes:
            label += " hides " + ",".join(str(t) for t in obj.occludes)
        elif obj.hides_cable:
            label += " hides a cable"
        top = obj.polygon[np.argmin(obj.polygon[:, 1])]
        org = (int(round(top[0] - 20 * unit)), max(int(12 * unit), int(round(top[1] - 6 * unit))))
        cv2.putText(
            out, label, org, font, 0.55 * unit, OBJECT_COLOUR, max(1, int(1.5 * unit)), cv2.LINE_AA
        )


def _draw_plans(out: np.ndarray, result: PerceptionResult, unit: float) -> None:
    line = max(2, int(round(2 * unit)))
    for plan in result.plans:
        if isinstance(plan, PushPlan):
            pts = np.round(plan.path).astype(np.int32)
            if len(pts) >= 2:
                cv2.polylines(out, [pts.reshape(-1, 1, 2)], False, PLAN_COLOUR, line, cv2.LINE_AA)
                # The arrowhead on the last stretch, pointing the way the gripper moves.
                tail = pts[max(0, len(pts) - 1 - max(2, len(pts) // 6))]
                cv2.arrowedLine(
                    out,
                    tuple(map(int, tail)),
                    tuple(map(int, pts[-1])),
                    PLAN_COLOUR,
                    line,
                    cv2.LINE_AA,
                    tipLength=0.5,
                )
            start = tuple(int(v) for v in np.round(plan.start_xy))
            cv2.circle(out, start, int(5 * unit), PLAN_COLOUR, -1, cv2.LINE_AA)
        elif isinstance(plan, DilationPlan):
            p = tuple(int(v) for v in np.round(plan.point_xy))
            r = int(7 * unit)
            cv2.line(out, (p[0] - r, p[1]), (p[0] + r, p[1]), PLAN_COLOUR, line, cv2.LINE_AA)
            cv2.line(out, (p[0], p[1] - r), (p[0], p[1] + r), PLAN_COLOUR, line, cv2.LINE_AA)
            ring = max(r + 2, int(round(plan.clearance_px)))
            cv2.circle(out, p, ring, PLAN_COLOUR, max(1, line // 2), cv2.LINE_AA)


def _draw_untraced(out: np.ndarray, result: PerceptionResult, unit: float) -> None:
    """Dash the cable that no trace covers in the untraced colour (dashed, unlike any trace):
    its skeleton pixels in every other cell of a checkerboard about a cable width across."""
    r = max(1, int(round(1.5 * unit)))
    cell = max(3, int(round(max(result.cable_width_px, 3 * unit))))
    for stretch in result.untraced.stretches:
        for x, y in np.round(stretch).astype(int):
            if (x // cell + y // cell) % 2 == 0:
                cv2.circle(out, (int(x), int(y)), r, UNTRACED_COLOUR, -1)


def _draw_ridges(out: np.ndarray, ridges: np.ndarray) -> None:
    """Paint the ridge pixels (a boolean image of ``out``'s size) in the ridge colour."""
    out[ridges] = (0.4 * out[ridges] + 0.6 * np.array(RIDGE_COLOUR)).astype(np.uint8)


def draw_overlay(
    rgb: np.ndarray, result: PerceptionResult, ridges: np.ndarray | None = None
) -> np.ndarray:
    """Return an RGB uint8 overlay of ``result`` on ``rgb`` (the input is not modified);
    ``ridges``, a boolean image of the same size, is drawn under everything else."""
    h, w = rgb.shape[:2]
    # Dim the picture so that the traces stand out on light and dark tables alike.
    out = (rgb.astype(np.float32) * 0.55 + 40).clip(0, 255).astype(np.uint8)
    if ridges is not None:
        _draw_ridges(out, ridges)
    unit = max(1.0, min(h, w) / 1080.0)
    thick = max(2, int(round(max(result.cable_width_px * 0.35, 2 * unit))))
    font = cv2.FONT_HERSHEY_SIMPLEX
    for hub in result.hubs:
        cv2.polylines(
            out,
            [np.round(hub.corners).astype(np.int32)],
            True,
            (90, 160, 255),
            max(1, int(2 * unit)),
            cv2.LINE_AA,
        )
    _draw_objects(out, result, unit)
    _draw_untraced(out, result, unit)
    colours = palette(max(1, len(result.cables)))
    for cable, colour in zip(result.cables, colours, strict=False):
        pts = np.round(cable.path).astype(np.int32).reshape(-1, 1, 2)
        if len(pts) >= 2:
            cv2.polylines(out, [pts], False, colour, thick, cv2.LINE_AA)
        end = tuple(int(v) for v in np.round(cable.path[-1]))
        r = int(6 * unit)
        if cable.stop is StopReason.CONNECTOR:
            cv2.circle(out, end, r, colour, max(1, int(2 * unit)), cv2.LINE_AA)
        else:
            cv2.line(
                out,
                (end[0] - r, end[1] - r),
                (end[0] + r, end[1] + r),
                (255, 60, 60),
                max(2, int(2 * unit)),
                cv2.LINE_AA,
            )
            cv2.line(
                out,
                (end[0] - r, end[1] + r),
                (end[0] + r, end[1] - r),
                (255, 60, 60),
                max(2, int(2 * unit)),
                cv2.LINE_AA,
            )
    for d in result.divergence_points:
        xy = tuple(int(v) for v in np.round(d.xy))
        r = int(9 * unit)
        if d.kind is DivergenceKind.CLUSTER:
            cv2.circle(out, xy, r, (255, 0, 255), max(2, int(2 * unit)), cv2.LINE_AA)
        else:
            diamond = np.array([[0, -r], [r, 0], [0, r], [-r, 0]]) + np.array(xy)
            cv2.polylines(
                out,
                [diamond.astype(np.int32)],
                True,
                (255, 140, 0),
                max(2, int(2 * unit)),
                cv2.LINE_AA,
            )
    _draw_plans(out, result, unit)
    for t in result.second_tries:
        x, y = (int(v) for v in np.round(t.xy))
        r = int(4 * unit)
        cv2.rectangle(out, (x - r, y - r), (x + r, y + r), (255, 255, 255), max(1, int(unit)))
    paired = result.paired_connectors
    for c in result.connectors:
        xy = tuple(int(v) for v in np.round(c.xy))
        colour = (255, 255, 255) if c.id in paired else (255, 200, 0)
        cv2.circle(out, xy, int(4 * unit), colour, -1, cv2.LINE_AA)
        cv2.putText(
            out,
            str(c.id),
            (xy[0] + int(6 * unit), xy[1] - int(6 * unit)),
            font,
            0.6 * unit,
            colour,
            max(1, int(1.5 * unit)),
            cv2.LINE_AA,
        )
    return out
