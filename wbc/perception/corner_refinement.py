"""Sub-pixel refinement of a tag's four black-square corners in a grey image (the package's own refiners).

* :func:`refine_edge_lines`: fit a straight line to each edge of the black square and intersect neighbouring lines.
  Every edge contributes a few hundred gradient samples, and the edge of a blurred step stays where it was, so blur
  does not pull the corners inward as a corner detector's does.
* :func:`refine_subpix_adaptive`: ``cv2.cornerSubPix`` with a window of about half a tag cell.
"""

from __future__ import annotations

import cv2
import numpy as np

from wbc.perception._quad import quad_side_px
from wbc.perception.triangulation import undistort_px

#: Cells across a 36h11 tag's black square.
_CELLS = 8
_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 0.01)
#: each corner's next and previous corner (TL, TR, BR, BL order)
_NEXT = np.array([1, 2, 3, 0])
_PREV = np.array([3, 0, 1, 2])


def refine_subpix_adaptive(gray: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """(4, 2) corners refined by ``cv2.cornerSubPix`` with half-window w = clip(round(0.6 cell), 3, 5) [px], cell =
    mean edge / 8: the window sees little more than the corner of the black border and the white around it. A corner
    that would move by more than w keeps its input position. Returns a new array."""
    w = int(np.clip(round(0.6 * quad_side_px(corners) / _CELLS), 3, 5))
    pts = corners.astype(np.float32).reshape(4, 1, 2)
    refined = cv2.cornerSubPix(gray, pts, (w, w), (-1, -1), _SUBPIX_CRITERIA).reshape(4, 2).astype(np.float64)
    far = np.linalg.norm(refined - corners, axis=1) > w
    refined[far] = corners[far]
    return refined


def refine_edge_lines(gray: np.ndarray, corners: np.ndarray, camera: tuple[np.ndarray, np.ndarray] | None = None,
                      iterations: int = 2, step_px: float = 0.5) -> np.ndarray:
    """(4, 2) corners (TL, TR, BR, BL, black inside) refined by fitting a line to each edge [px]; a new array.

    For each edge a_k -> a_{k+1} (outward normal n), at m ~ edge length points p_j along its middle 76 %, the grey
    level I is sampled bilinearly along p_j + s n, s in [-r, r] every ``step_px``, r = clip(cell, 2, 6) px (cell =
    mean edge / 8); the dark-to-light gradient g(s) = (I(s + h) - I(s - h)) / 2h, less 10 % of its peak and clipped
    at 0, gives the edge point p_j + n sum(g s) / sum(g) (light-to-dark edges of the data cells weigh nothing). A
    line through the points (weighted by sum g, total least squares) per edge; corner k = intersection of the lines
    of edges k-1 and k. Repeated ``iterations`` times from the new corners. If ``camera`` = (K, dist) is given and
    has distortion, the edge points are undistorted before the line fits and the corners distorted back (a tag's
    edges are straight only in the undistorted image). Returns the input corners if any corner would move by more
    than max(2 px, one cell) or an edge has too few samples.
    """
    c0 = np.asarray(corners, dtype=np.float64)
    side = quad_side_px(c0)
    cell = side / _CELLS
    r = float(np.clip(cell, 2.0, 6.0))
    h, w = gray.shape
    lo = np.maximum(np.floor(c0.min(axis=0) - r - 3.0).astype(int), 0)
    hi = np.minimum(np.ceil(c0.max(axis=0) + r + 4.0).astype(int), (w, h))
    if np.any(hi - lo < 4):
        return c0.copy()
    patch = gray[lo[1]:hi[1], lo[0]:hi[0]].astype(np.float32)
    distorted = camera is not None and bool(np.any(camera[1]))
    s = np.arange(-r, r + 1e-9, step_px)
    m = int(np.clip(side, 6, 400))
    t = np.linspace(0.12, 0.88, m)
    c = c0.copy()
    for _ in range(iterations):
        a, b = c, c[_NEXT]                                                # edge k: a[k] -> b[k]
        e = (b - a) / np.sqrt(((b - a) ** 2).sum(axis=1))[:, None]
        n = np.column_stack([e[:, 1], -e[:, 0]])
        n *= np.sign((((a + b) / 2.0 - c.mean(axis=0)) * n).sum(axis=1))[:, None]   # outward
        base = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]      # (4, m, 2)
        pts = base[:, :, None, :] + s[None, None, :, None] * n[:, None, None, :]   # (4, m, ns, 2)
        prof = cv2.remap(patch, (pts[..., 0] - lo[0]).reshape(4 * m, -1).astype(np.float32),
                         (pts[..., 1] - lo[1]).reshape(4 * m, -1).astype(np.float32),
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        g = (prof[:, 2:] - prof[:, :-2]) / (2.0 * step_px)
        g = np.maximum(g - 0.1 * g.max(axis=1, keepdims=True), 0.0)
        weight = g.sum(axis=1)
        offset = (g @ s[1:-1]) / np.maximum(weight, 1e-12)
        q = (base.reshape(4 * m, 2) + offset[:, None] * np.repeat(n, m, axis=0))
        if distorted:
            K, dist = camera
            q = undistort_px(q, K, dist)
        q, weight = q.reshape(4, m, 2), weight.reshape(4, m)
        # per edge, the samples weighing more than 30 % of the edge's median; a weighted total-least-squares line
        # through them: the centroid q0 and the major axis of the weighted scatter (closed form of the 2x2 case)
        wk = np.where(weight > 0.3 * np.median(weight, axis=1, keepdims=True), weight, 0.0)
        if np.any(np.count_nonzero(wk, axis=1) < 3):
            return c0.copy()
        q0 = np.einsum("km,kmi->ki", wk, q) / wk.sum(axis=1)[:, None]
        d = q - q0[:, None, :]
        dx, dy = d[..., 0], d[..., 1]
        sxx, syy, sxy = ((wk * dx * dx).sum(axis=1), (wk * dy * dy).sum(axis=1), (wk * dx * dy).sum(axis=1))
        angle = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
        direction = np.column_stack([np.cos(angle), np.sin(angle)])
        # corner k where the lines of edges k-1 and k meet: p1 + u d1 = p2 + v d2, u = (r x d2) / (d1 x d2)
        p1, d1, p2, d2 = q0[_PREV], direction[_PREV], q0, direction
        cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        if np.any(np.abs(cross) < 1e-6):
            return c0.copy()
        rr = p2 - p1
        new = p1 + ((rr[:, 0] * d2[:, 1] - rr[:, 1] * d2[:, 0]) / cross)[:, None] * d1
        if distorted:
            K, dist = camera
            xy = np.column_stack([(new - K[:2, 2]) @ np.linalg.inv(K[:2, :2]).T, np.ones(4)])
            new = cv2.projectPoints(xy, np.zeros(3), np.zeros(3), K, dist)[0].reshape(4, 2)
        if np.max(np.sqrt(((new - c0) ** 2).sum(axis=1))) > max(2.0, cell):
            return c0.copy()
        done = np.max(np.sqrt(((new - c) ** 2).sum(axis=1))) < 0.01
        c = new
        if done:
            break
    return c
