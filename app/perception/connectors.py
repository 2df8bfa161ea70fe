"""Connectors: where each trace starts.

Three sources, in the order the pipeline tries them:

* :func:`connectors_on_hubs`: a connector is where a cable enters a hub.
  - Cable pixels within a thin band around each hub (a plug, or the cable itself) form one blob
    per cable. A blob that runs too far along the hub's border is a cable lying past the hub,
    and one with little cable leading outwards is a cable touching the hub's side.
  - A cable end that stops just short of a hub, pointing at it, with cable running out from it,
    is plugged in too: its plug is not in the mask (a grey plug on a light table).
  - Where a plug hides the cable's first widths, the cable may leave the plug anywhere. The
    exits of all plugs of a hub are assigned at once, one cable per plug, by least total turn
    from the hub's outward direction.
* :func:`free_cable_ends`: without hubs, the tips of the cable mask's skeleton (ignoring the
  short spurs a skeleton grows at crossings) are where cables end. With hubs,
  :func:`with_unclaimed_cable_ends` adds the ends that stop against something dark and that no
  connector found on a hub accounts for: cables of a hub the hub stage missed, or plugged in
  with a longer gap than the hub's own rules allow.
* :func:`connectors_from_points`: the user's own start points (``--starts``).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Sequence

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment
from skimage.morphology import skeletonize

from app.config import HubConfig
from app.perception.hubs import smoothed_gray
from app.perception.objects import SceneObject
from app.perception.segmentation import CableMask
from app.perception.types import Connector, Hub

logger = logging.getLogger(__name__)

# A cable end at most this far outside a foreground object's outline (in cable widths), or just
# inside it, runs under the object.
_OBJECT_EDGE_WIDTHS = 2.0

_NEIGHBOURS = np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]], np.float32)


def component_pixels(
    labels: np.ndarray, stats: np.ndarray, i: int
) -> tuple[np.ndarray, np.ndarray]:
    """(xs, ys) of component ``i``, looked for only inside its bounding box."""
    x, y, w, h = (int(v) for v in stats[i, :4])
    ys, xs = np.nonzero(labels[y : y + h, x : x + w] == i)
    return xs + x, ys + y


def hub_label_image(seg: CableMask, hubs: Sequence[Hub]) -> np.ndarray:
    """Label image at working scale: 0 = no hub, i + 1 = hub i."""
    labels = np.zeros(seg.mask.shape, np.int32)
    for hub in hubs:
        poly = np.round(seg.to_work(hub.corners)).astype(np.int32)
        cv2.fillConvexPoly(labels, poly, hub.id + 1)
    return labels


def _ray_coverage(mask: np.ndarray, start: np.ndarray, heading: float, length: float) -> float:
    """Fraction of the straight ray from ``start`` along ``heading`` that lies on the mask."""
    t = np.linspace(0.0, length, max(2, int(length)))
    xs = np.round(start[0] + t * math.cos(heading)).astype(int)
    ys = np.round(start[1] + t * math.sin(heading)).astype(int)
    ok = (xs >= 0) & (ys >= 0) & (xs < mask.shape[1]) & (ys < mask.shape[0])
    hits = np.zeros(len(t), bool)
    hits[ok] = mask[ys[ok], xs[ok]] > 0
    return float(hits.mean())


def connectors_on_hubs(seg: CableMask, hubs: Sequence[Hub], cfg: HubConfig) -> list[Connector]:
    """One connector per cable entering a hub, numbered hub by hub along each hub's border."""
    if seg.is_empty or not hubs:
        return []
    w = seg.width_work
    band_px = cfg.contact_band_widths * w
    labels = hub_label_image(seg, hubs)
    outside = (labels == 0).astype(np.uint8)
    dist_out = cv2.distanceTransform(outside, cv2.DIST_L2, 3)
    near = (dist_out <= band_px) & (seg.mask > 0)
    n, blob_labels, blob_stats, _ = cv2.connectedComponentsWithStats(near.astype(np.uint8), 8)
    # (hub, xy_work, heading, score, exit_work or None), and the blobs they come from
    found: list[tuple[int, np.ndarray, float, float, np.ndarray | None]] = []
    accepted: list[int] = []
    for i in range(1, n):
        xs, ys = component_pixels(blob_labels, blob_stats, i)
        pts = np.stack([xs, ys], axis=1).astype(np.float64)
        if len(pts) < 0.5 * w * w:
            continue
        d = dist_out[ys, xs]
        # Which hub: the one the blob's innermost pixels touch.
        inner = pts[d <= d.min() + 0.5 * w]
        hub_ids = labels[
            np.clip(np.round(inner[:, 1]).astype(int), 0, labels.shape[0] - 1),
            np.clip(np.round(inner[:, 0]).astype(int), 0, labels.shape[1] - 1),
        ]
        hub = (
            _nearest_hub(seg, hubs, inner.mean(axis=0))
            if not hub_ids.any()
            else int(np.bincount(hub_ids[hub_ids > 0]).argmax() - 1)
        )
        if d.min() > 1.5:
            continue  # the cable passes near the hub without touching it
        border = pts
        extent = float(np.linalg.norm(border.max(axis=0) - border.min(axis=0)))
        if extent > cfg.max_connector_extent_widths * w:
            logger.debug(
                "blob at %s runs %.1f widths along a hub: not a connector",
                seg.to_image(border.mean(axis=0)),
                extent / w,
            )
            continue
        xy = border.mean(axis=0)
        heading = _outward_normal(seg, hubs[hub], xy)
        score = _ray_coverage(seg.mask, xy, heading, 3.0 * w)
        if score < cfg.min_connector_score:
            continue  # a cable touching the hub's side, not a plug or cable leaving it
        found.append((hub, xy, heading, score, None))
        accepted.append(i)
    found = _merge_close(found, cfg.min_connector_spacing_widths * w)
    taken = np.isin(blob_labels, accepted)
    found += _cables_ending_short_of_a_hub(seg, hubs, labels, dist_out, taken, cfg)
    found.sort(key=lambda f: (f[0], f[1][1], f[1][0]))
    plugs = _plug_blobs(seg, [f[1] for f in found], labels)
    assigned = _assign_exits(
        [_plug_exit_candidates(seg, plugs, i, f[1], labels) for i, f in enumerate(found)],
        [f[2] for f in found],
        w,
    )
    connectors = []
    for i, (hub, xy, heading, score, preset_exit) in enumerate(found):
        exit_xy = None
        ex = assigned[i]
        if (
            ex is None
            and preset_exit is not None
            and all(
                a is None or np.linalg.norm(a[0] - preset_exit) >= 1.5 * seg.width_work
                for a in assigned
            )
        ):
            ex = (preset_exit, heading)  # its cable's tip, unless a neighbour's plug exit
        if ex is not None:
            exit_work, heading = ex
            exit_xy = tuple(float(v) for v in seg.to_image(exit_work))
        connectors.append(
            Connector(
                id=i,
                xy=tuple(float(v) for v in seg.to_image(xy)),
                heading_rad=heading,
                hub=hub,
                score=round(score, 3),
                exit_xy=exit_xy,
            )
        )
    logger.debug("connectors on hubs: %d", len(connectors))
    return connectors


def _cables_ending_short_of_a_hub(seg, hubs, labels, dist_out, taken, cfg: HubConfig):
    """Connectors whose plug is not in the cable mask (a grey plug on a light table): a cable
    end that stops within ``plug_gap_widths`` of a hub, pointing at it. The connector is on the
    hub's border, its cable's start (the exit) where the mask begins."""
    w = seg.width_work
    band = cfg.plug_gap_widths * w
    near = (dist_out <= band) & (seg.mask > 0)
    n, comp, stats, _ = cv2.connectedComponentsWithStats(near.astype(np.uint8), 8)
    found = []
    for i in range(1, n):
        xs, ys = component_pixels(comp, stats, i)
        if len(xs) < 0.5 * w * w or taken[ys, xs].any():
            continue  # too small, or the cable of a connector already found
        d = dist_out[ys, xs]
        if d.min() > band - 1.0 * w:
            continue  # only grazes the band
        # Several cables can end in one component (joined by a cable lying across their
        # plugs): one tip per cluster of the pixels nearest the hub.
        tip_sel = d <= d.min() + 1.0 * w
        bx, by = int(xs.min()), int(ys.min())
        tip_img = np.zeros((int(ys.max()) - by + 1, int(xs.max()) - bx + 1), np.uint8)
        tip_img[ys[tip_sel] - by, xs[tip_sel] - bx] = 1
        m, tips = cv2.connectedComponents(tip_img, connectivity=8)
        for t in range(1, m):
            ty, tx = np.nonzero(tips == t)
            ty, tx = ty + by, tx + bx
            if len(tx) < 0.3 * w * w:
                continue
            tip = np.array([tx.mean(), ty.mean()])
            d_tip = float(dist_out[ty, tx].min())
            # Which way the cable runs from its tip: its pixels within 3 widths of the tip and
            # 1.5 widths farther from the hub. The band ends at plug_gap_widths, so a tip
            # deeper in it than 2.5 widths has none inside the band: those are read from the
            # tip's own piece of the mask.
            beyond = _mean_beyond(xs, ys, dist_out, tip, d_tip + 1.5 * w, 3.0 * w)
            if beyond is None:
                beyond = _cable_beyond_tip(seg.mask, dist_out, tip, d_tip + 1.5 * w, 3.0 * w)
            if beyond is None:
                continue
            along = beyond - tip
            hub = _nearest_hub(seg, hubs, tip)
            outward = _outward_normal(seg, hubs[hub], tip)
            heading = math.atan2(along[1], along[0])
            if math.cos(heading - outward) < 0.7:
                continue  # a cable passing by the hub, not ending at it
            xy = tip - d_tip * np.array([math.cos(outward), math.sin(outward)])
            score = _ray_coverage(seg.mask, tip, heading, 3.0 * w)
            if score < cfg.min_connector_score:
                continue  # no cable runs out from here: the bend of a cable near the hub
            found.append((hub, xy, heading, score, tip))
    return _merge_close(found, cfg.min_connector_spacing_widths * w)


def _cable_beyond_tip(
    mask: np.ndarray, dist_out: np.ndarray, tip: np.ndarray, min_dist: float, radius: float
) -> np.ndarray | None:
    """The mean of the cable pixels of ``mask`` within ``radius`` of ``tip`` (working
    pixels) and at least ``min_dist`` from the hubs (``dist_out``), that lie in the mask's
    connected piece holding the tip; None when there are none."""
    h, w = mask.shape
    r = int(math.ceil(radius))
    x0, y0 = max(0, int(tip[0]) - r), max(0, int(tip[1]) - r)
    x1, y1 = min(w, int(tip[0]) + r + 2), min(h, int(tip[1]) + r + 2)
    window = (mask[y0:y1, x0:x1] > 0).astype(np.uint8)
    _, pieces = cv2.connectedComponents(window, connectivity=8)
    tx = min(max(int(round(tip[0])) - x0, 0), x1 - x0 - 1)
    ty = min(max(int(round(tip[1])) - y0, 0), y1 - y0 - 1)
    own = pieces[ty, tx]
    if own == 0:
        return None
    ys, xs = np.nonzero(pieces == own)
    return _mean_beyond(xs + x0, ys + y0, dist_out, tip, min_dist, radius)


def _mean_beyond(
    xs: np.ndarray,
    ys: np.ndarray,
    dist_out: np.ndarray,
    tip: np.ndarray,
    min_dist: float,
    radius: float,
) -> np.ndarray | None:
    """The mean of the pixels (``xs``, ``ys``) within ``radius`` of ``tip`` and at least
    ``min_dist`` from the hubs (``dist_out``); None when there are none."""
    sel = (np.hypot(xs - tip[0], ys - tip[1]) <= radius) & (dist_out[ys, xs] >= min_dist)
    if not sel.any():
        return None
    return np.array([xs[sel].mean(), ys[sel].mean()], np.float64)


def _plug_blobs(seg: CableMask, points: Sequence[np.ndarray], hub_labels: np.ndarray):
    """Label image of the plugs: parts of the mask thicker than a cable, next to each
    connector (label i + 1 for connector i; 0 elsewhere)."""
    w = seg.width_work
    k = max(3, int(round(1.35 * w)) | 1)
    thick = cv2.morphologyEx(
        seg.mask, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    )
    thick[hub_labels > 0] = 0
    _, comp = cv2.connectedComponents(thick, connectivity=8)
    plugs = np.zeros(seg.mask.shape, np.int32)
    # how far each plug pixel is from the connector it went to (two plugs side by side can
    # be one thick component: each pixel goes to the nearer connector)
    nearest = np.full(seg.mask.shape, np.inf)
    r = int(math.ceil(4.0 * w))
    for i, p in enumerate(points):
        x, y = int(round(p[0])), int(round(p[1]))
        x0, y0 = max(0, x - r), max(0, y - r)
        win = comp[y0 : y + r + 1, x0 : x + r + 1]
        ys, xs = np.nonzero(win)
        if len(xs) == 0:
            continue
        d2 = (xs + x0 - p[0]) ** 2 + (ys + y0 - p[1]) ** 2
        j = int(np.argmin(d2))
        if d2[j] > (1.0 * w) ** 2:
            continue  # nothing thick at the connector: no plug, the cable starts right there
        label = win[ys[j], xs[j]]
        # The plug: that thick component, but only its part near the connector (a crossing
        # right beside the plug must not be taken for it).
        yy, xx = np.nonzero(win == label)
        yy, xx = yy + y0, xx + x0
        dist = np.hypot(xx - p[0], yy - p[1])
        sel = (dist <= r) & (dist < nearest[yy, xx])
        plugs[yy[sel], xx[sel]] = i + 1
        nearest[yy[sel], xx[sel]] = dist[sel]
    return plugs


def _plug_exit_candidates(
    seg: CableMask,
    plugs: np.ndarray,
    i: int,
    connector_xy: np.ndarray,
    hub_labels: np.ndarray,
) -> list[tuple[np.ndarray, float]]:
    """Every place where a cable leaves connector ``i``'s plug, with the cable's heading
    there (away from the plug). Neighbouring plugs can share a candidate: which cable belongs
    to which plug is settled for all plugs at once (:func:`_assign_exits`)."""
    w = seg.width_work
    r = int(math.ceil(6.0 * w))
    # The plug lies within a few widths of its connector (see _plug_blobs).
    px, py = int(round(connector_xy[0])), int(round(connector_xy[1]))
    rr = int(math.ceil(4.0 * w)) + 1
    wx0, wy0 = max(0, px - rr), max(0, py - rr)
    ys, xs = np.nonzero(plugs[wy0 : py + rr + 1, wx0 : px + rr + 1] == i + 1)
    if len(xs) == 0:
        return []
    xs, ys = xs + wx0, ys + wy0
    cx, cy = float(xs.mean()), float(ys.mean())
    x0, y0 = max(0, int(cx) - r), max(0, int(cy) - r)
    x1, y1 = min(plugs.shape[1], int(cx) + r + 1), min(plugs.shape[0], int(cy) + r + 1)
    own = (plugs[y0:y1, x0:x1] == i + 1).astype(np.uint8)
    any_plug = cv2.dilate((plugs[y0:y1, x0:x1] > 0).astype(np.uint8), np.ones((3, 3), np.uint8))
    cable = (seg.mask[y0:y1, x0:x1] > 0) & (hub_labels[y0:y1, x0:x1] == 0)
    ring = cv2.dilate(own, np.ones((3, 3), np.uint8), iterations=3) & ~cv2.dilate(
        own, np.ones((3, 3), np.uint8), iterations=1
    )
    ring = ring.astype(bool) & cable & (any_plug == 0)
    n, _, stats, cents = cv2.connectedComponentsWithStats(ring.astype(np.uint8), 8)
    beyond = cable & (any_plug == 0)
    by, bx = np.nonzero(beyond)
    out = []
    for j in range(1, n):
        if stats[j, cv2.CC_STAT_AREA] < 0.5 * w:
            continue
        e = np.array([cents[j][0] + x0, cents[j][1] + y0])
        # The cable's direction: towards the centre of the cable just beyond the exit.
        d2 = (bx + x0 - e[0]) ** 2 + (by + y0 - e[1]) ** 2
        near = (d2 <= (2.5 * w) ** 2) & (d2 >= (0.75 * w) ** 2)
        away = np.array([e[0] - cx, e[1] - cy])
        if near.sum() < w:
            continue
        v = np.array([bx[near].mean() + x0, by[near].mean() + y0]) - e
        if np.dot(v, away) < -0.5 * np.linalg.norm(v) * np.linalg.norm(away):
            continue  # that cable runs back over the plug, not out of it
        out.append((e, math.atan2(v[1], v[0])))
    return out


def _assign_exits(candidates, outward, w: float):
    """One exit per plug, no exit for two plugs: the assignment of least total turn away
    from each hub's outward direction (a plug may keep no exit, at a cost)."""
    exits: list[np.ndarray] = []
    for cands in candidates:
        for e, _ in cands:
            if not any(np.linalg.norm(e - x) < 1.5 * w for x in exits):
                exits.append(e)
    n, m = len(candidates), len(exits)
    if n == 0 or m == 0:
        return [None] * n
    no_exit = 1.5
    cost = np.full((n, m + n), 1e6)
    heading = np.zeros((n, m))
    for i, cands in enumerate(candidates):
        cost[i, m + i] = no_exit
        for e, h in cands:
            k = int(np.argmin([np.linalg.norm(e - x) for x in exits]))
            c = 1.0 - math.cos(h - outward[i])
            if c < cost[i, k]:
                cost[i, k] = c
                heading[i, k] = h
    rows, cols = linear_sum_assignment(cost)
    result: list[tuple[np.ndarray, float] | None] = [None] * n
    for i, k in zip(rows, cols, strict=True):
        if k < m and cost[i, k] < no_exit:
            result[i] = (exits[k], float(heading[i, k]))
    return result


def arrival_labels(seg: CableMask, connectors: Sequence[Connector], radius_widths: float):
    """Label image (working scale) of where a trace counts as arriving at each connector
    (label id + 1): a disc of ``radius_widths`` around it and, for a plug, the stretch from
    the connector to where its cable leaves the plug."""
    labels = np.zeros(seg.mask.shape, np.int32)
    r = max(1, int(round(radius_widths * seg.width_work)))
    for c in connectors:
        xy = np.round(seg.to_work(np.array(c.xy))).astype(int)
        cv2.circle(labels, (int(xy[0]), int(xy[1])), r, c.id + 1, -1)
        if c.exit_xy is not None:
            ex = np.round(seg.to_work(np.array(c.exit_xy))).astype(int)
            cv2.line(
                labels,
                (int(xy[0]), int(xy[1])),
                (int(ex[0]), int(ex[1])),
                c.id + 1,
                max(1, int(round(seg.width_work))),
            )
            cv2.circle(labels, (int(ex[0]), int(ex[1])), max(1, r // 2), c.id + 1, -1)
    return labels


def _outward_normal(seg: CableMask, hub: Hub, xy: np.ndarray) -> float:
    """Heading (rad) of the normal of the hub side nearest ``xy``, pointing away from the hub."""
    corners = seg.to_work(hub.corners)
    centre = corners.mean(axis=0)
    best = (math.inf, 0.0)
    for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True):
        ab = b - a
        t = float(np.clip(np.dot(xy - a, ab) / max(np.dot(ab, ab), 1e-9), 0.0, 1.0))
        dist = float(np.linalg.norm(a + t * ab - xy))
        if dist < best[0]:
            n = np.array([-ab[1], ab[0]])
            if np.dot(n, (a + b) / 2 - centre) < 0:
                n = -n
            best = (dist, math.atan2(n[1], n[0]))
    return best[1]


def _hub_centre_work(seg: CableMask, hub: Hub) -> np.ndarray:
    return seg.to_work(hub.corners.mean(axis=0))


def _nearest_hub(seg: CableMask, hubs: Sequence[Hub], xy: np.ndarray) -> int:
    d = [float(np.linalg.norm(_hub_centre_work(seg, h) - xy)) for h in hubs]
    return int(np.argmin(d))


def _merge_close(found, min_spacing: float):
    """Merge connectors on the same hub closer than ``min_spacing`` (one plug split in two)."""
    merged: list = []
    for f in sorted(found, key=lambda f: -f[3]):
        if any(m[0] == f[0] and np.linalg.norm(m[1] - f[1]) < min_spacing for m in merged):
            continue
        merged.append(f)
    return merged


def free_cable_ends(seg: CableMask, cfg: HubConfig) -> list[Connector]:
    """The free ends of the cables: skeleton tips whose branch is long enough to be a cable."""
    if seg.is_empty:
        return []
    w = seg.width_work
    skel = skeletonize(seg.mask > 0).astype(np.uint8)
    count = cv2.filter2D(skel.astype(np.float32), -1, _NEIGHBOURS, borderType=cv2.BORDER_CONSTANT)
    tips = np.argwhere((skel > 0) & (count == 1))
    min_branch = cfg.free_end_min_branch_widths * w
    ends: list[tuple[np.ndarray, float]] = []
    for y, x in tips:
        walked = _walk_branch(skel, count, int(x), int(y), int(math.ceil(min_branch)))
        if walked is None:
            continue  # a spur: the branch meets a junction sooner than a cable end would
        tip = np.array([x, y], np.float64)
        v = walked - tip
        ends.append((tip, math.atan2(v[1], v[0])))
    ends.sort(key=lambda e: (e[0][0], e[0][1]))
    return [
        Connector(
            id=i,
            xy=tuple(float(v) for v in seg.to_image(tip)),
            heading_rad=heading,
            hub=None,
            score=round(_ray_coverage(seg.mask, tip, heading, 3.0 * w), 3),
        )
        for i, (tip, heading) in enumerate(ends)
    ]


def with_unclaimed_cable_ends(
    seg: CableMask,
    hubs: Sequence[Hub],
    objects: Sequence[SceneObject],
    on_hubs: Sequence[Connector],
    cfg: HubConfig,
) -> list[Connector]:
    """The connectors on the hubs, and the free cable ends that they do not account for.

    Without its end, a cable would be traced one way only. A cable ending far from every hub
    found is plugged into one the hub stage missed (a black hub on a dark, busy table); one
    ending within a plug's length of a hub, but not within a plug's length of a connector
    found there, is plugged into that hub. An end at a foreground object's edge is a cable
    running under the object, and an end must stop against something dark
    (:func:`_ends_at_something_dark`): a loose cable's end, or a gap in the mask, has bare
    table beyond it."""
    if seg.is_empty:
        return list(on_hubs)
    w = seg.width_work
    labels = hub_label_image(seg, hubs)
    dist_to_hub = (
        cv2.distanceTransform((labels == 0).astype(np.uint8), cv2.DIST_L2, 3) if hubs else None
    )
    taken = [seg.to_work(np.array(c.xy)) for c in on_hubs] + [
        seg.to_work(np.array(c.exit_xy)) for c in on_hubs if c.exit_xy is not None
    ]
    smooth = smoothed_gray(seg)
    reach = _OBJECT_EDGE_WIDTHS * seg.cable_width_px
    extra = []
    for end in free_cable_ends(seg, cfg):
        xy = seg.to_work(np.array(end.xy))
        x, y = (int(round(v)) for v in np.clip(xy, 0, np.array(labels.shape[::-1]) - 1))
        if dist_to_hub is not None and dist_to_hub[y, x] <= cfg.plug_gap_widths * w:
            # The end of a plugged-in cable that the hub's own rules did not take (a grey
            # plug on a light table can leave a longer gap than they allow); the tip of a
            # plug whose connector was found lies within a plug's length of it.
            if any(np.linalg.norm(xy - t) <= cfg.plug_gap_widths * w for t in taken):
                continue
            end = dataclasses.replace(end, hub=_nearest_hub(seg, hubs, xy))
        if any(np.linalg.norm(xy - t) < cfg.min_connector_spacing_widths * w for t in taken):
            continue
        if any(
            -reach
            <= cv2.pointPolygonTest(o.polygon.astype(np.float32), end.xy, True)
            <= 0.5 * seg.cable_width_px
            for o in objects
        ):
            continue
        if not _ends_at_something_dark(seg, smooth, xy, end.heading_rad, cfg):
            continue  # a loose end, or a gap in the mask: nothing it could be plugged into
        extra.append(end)
    if extra:
        logger.info("%d cable end(s) no hub connector accounts for: traced from too", len(extra))
    return list(on_hubs) + [
        dataclasses.replace(end, id=len(on_hubs) + i) for i, end in enumerate(extra)
    ]


def _ends_at_something_dark(
    seg: CableMask, smooth: np.ndarray, tip: np.ndarray, heading: float | None, cfg: HubConfig
) -> bool:
    """Does the cable end against something darker than (nearly) all the table beside its
    last widths, as a hub is, within a plug's length beyond its tip?"""
    if heading is None:
        return False
    w = seg.width_work
    h, wd = smooth.shape
    into = np.array([math.cos(heading), math.sin(heading)])  # from the tip into the cable
    side = np.array([-into[1], into[0]])

    def sample(points: np.ndarray) -> np.ndarray:
        xs = np.round(points[:, 0]).astype(int)
        ys = np.round(points[:, 1]).astype(int)
        ok = (xs >= 0) & (ys >= 0) & (xs < wd) & (ys < h)
        ok[ok] &= seg.mask[ys[ok], xs[ok]] == 0
        return smooth[ys[ok], xs[ok]]

    beyond = np.arange(0.5, cfg.plug_gap_widths + 1.0, 0.5) * w
    ahead = sample(tip[None, :] - beyond[:, None] * into[None, :])
    # Beside the cable from a plug's length back (nearer, the hub itself can be beside it).
    back = np.arange(1.5, 5.0, 0.5) * w
    lateral = np.concatenate(
        [
            sample(tip[None, :] + back[:, None] * into[None, :] + off * w * side[None, :])
            for off in (-2.5, -1.5, 1.5, 2.5)
        ]
    )
    if len(ahead) == 0 or len(lateral) < 4:
        return False
    table = float(np.percentile(lateral, 10))
    return float(ahead.min()) < table - cfg.min_darkness_noise_ratio * seg.noise


def _walk_branch(skel, count, x: int, y: int, steps: int) -> np.ndarray | None:
    """Follow the skeleton from a tip; the point reached after ``steps`` pixels, or None if a
    junction (or the branch's other tip) comes first."""
    h, w = skel.shape
    prev = (-1, -1)
    cur = (x, y)
    for _ in range(steps):
        cx, cy = cur
        nxt = None
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                nx, ny = cx + dx, cy + dy
                if (dx or dy) and 0 <= nx < w and 0 <= ny < h and skel[ny, nx] and (nx, ny) != prev:
                    if nxt is not None and (abs(nx - nxt[0]) + abs(ny - nxt[1])) > 1:
                        return None  # two ways on: a junction
                    nxt = nxt or (nx, ny)
        if nxt is None or count[nxt[1], nxt[0]] >= 3:
            return None
        prev, cur = cur, nxt
    return np.array(cur, np.float64)


def connectors_from_points(points: Sequence[tuple[float, float]]) -> list[Connector]:
    """The user's start points as connectors (no hub, heading found by the tracer)."""
    return [
        Connector(id=i, xy=(float(x), float(y)), heading_rad=None, hub=None, score=1.0)
        for i, (x, y) in enumerate(points)
    ]
