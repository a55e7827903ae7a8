"""One-pixel skeletons and their order: endpoints, junctions, the main path, graph walks.

The ordered centreline of a gasket or channel is the shortest 8-connected path between the
skeleton's two endpoints (open) or around its loop (closed); a shortest path ignores the
staircase pixels and short spurs a thinning leaves, where a naive depth-first walk would wander.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from skimage.morphology import skeletonize as _skeletonize

_NEIGHBOURS = np.ones((3, 3), np.float32)
_OFFSETS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


def skeletonize(mask: np.ndarray) -> np.ndarray:
    """The one-pixel-wide skeleton (scikit-image, as the authors) of a boolean mask."""
    return _skeletonize(np.asarray(mask, dtype=bool))


def degrees(skel: np.ndarray) -> np.ndarray:
    """Number of 8-neighbours of every skeleton pixel (0 off the skeleton)."""
    s = skel.astype(np.float32)
    count = cv2.filter2D(s, -1, _NEIGHBOURS, borderType=cv2.BORDER_CONSTANT) - s
    return np.where(skel, np.rint(count), 0).astype(np.int32)


def endpoints(skel: np.ndarray) -> np.ndarray:
    """(K,2) row, col of pixels with exactly one neighbour."""
    return np.argwhere(degrees(skel) == 1)


def main_path(skel: np.ndarray, min_branch: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """The longest endpoint-to-endpoint path and the side branches of min_branch px or more.

    What is left of the skeleton off the main path is a spur when it is short (thinning noise at
    a rope's tip or edge; pruned) and a real branch when it is long (a crossing, a loop).
    """
    path = order_open(skel)
    if len(path) == 0:
        return path, []
    on_path = np.zeros(skel.shape, np.uint8)
    on_path[path[:, 0], path[:, 1]] = 1
    near = cv2.dilate(on_path, np.ones((5, 5), np.uint8)).astype(bool)
    rest = (skel & ~near).astype(np.uint8)
    n, labels = cv2.connectedComponents(rest, connectivity=8)
    branches = [np.argwhere(labels == i) for i in range(1, n)]
    return path, [b for b in branches if len(b) >= min_branch]


def junctions(skel: np.ndarray) -> np.ndarray:
    """(K,2) pixels where three or more branches meet, after merging adjacent ones.

    Thinning leaves 'staircase' pixels with three neighbours on a plain curve; a pixel counts
    as a junction only if removing it and its neighbourhood splits the skeleton into 3+ parts.
    """
    deg = degrees(skel)
    cand = np.argwhere(deg >= 3)
    if len(cand) == 0:
        return cand
    labels_n, labels = cv2.connectedComponents((deg >= 3).astype(np.uint8), connectivity=8)
    found = []
    for lab in range(1, labels_n):
        blob = labels == lab
        ring = cv2.dilate(blob.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
        inner = cv2.dilate(blob.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
        boundary = skel & ring & ~inner
        n_parts, _ = cv2.connectedComponents(boundary.astype(np.uint8), connectivity=8)
        if n_parts - 1 >= 3:
            found.append(np.argwhere(blob).mean(axis=0))
    return np.array(found).reshape(-1, 2)


def _graph(skel: np.ndarray) -> tuple[coo_matrix, np.ndarray]:
    pix = np.argwhere(skel)
    index = -np.ones(skel.shape, np.int64)
    index[pix[:, 0], pix[:, 1]] = np.arange(len(pix))
    rows, cols, weights = [], [], []
    h, w = skel.shape
    for dr, dc in _OFFSETS:
        rr, cc = pix[:, 0] + dr, pix[:, 1] + dc
        ok = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
        src = np.nonzero(ok)[0]
        dst = index[rr[ok], cc[ok]]
        keep = dst >= 0
        rows.append(src[keep])
        cols.append(dst[keep])
        weights.append(np.full(int(keep.sum()), np.hypot(dr, dc)))
    g = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                   shape=(len(pix), len(pix)))
    return g, pix


def order_open(skel: np.ndarray) -> np.ndarray:
    """The path between the two endpoints farthest apart along the skeleton, (N,2) row, col."""
    ends = endpoints(skel)
    if len(ends) < 2:
        return np.empty((0, 2), np.int64)
    g, pix = _graph(skel)
    lookup = {tuple(p): i for i, p in enumerate(pix)}
    idx = [lookup[tuple(e)] for e in ends]
    dist, pred = dijkstra(g.tocsr(), indices=idx, return_predecessors=True)
    sub = dist[:, idx]
    sub[~np.isfinite(sub)] = -1
    a, b = np.unravel_index(int(np.argmax(sub)), sub.shape)
    row, t = pred[a], idx[b]
    order = [t]
    while order[-1] != idx[a]:
        order.append(row[order[-1]])
    return pix[order[::-1]]


def count_loops(skel: np.ndarray) -> int:
    """How many closed loops an 8-connected skeleton has (its holes: enclosed background)."""
    padded = np.pad(~skel, 1, constant_values=True).astype(np.uint8)
    n, _ = cv2.connectedComponents(padded, connectivity=4)
    return max(0, n - 2)  # label 0 is the skeleton itself, one label is the outside


def loop_core(skel: np.ndarray, max_iter: int = 200) -> np.ndarray:
    """The skeleton with every branch that ends somewhere eaten away: only its loops remain."""
    out = skel.copy()
    for _ in range(max_iter):
        tips = out & (degrees(out) <= 1)
        if not tips.any():
            break
        out &= ~tips
    return out


def order_loop(skel: np.ndarray, start: tuple[int, int], toward: tuple[int, int]) -> np.ndarray:
    """A closed skeleton walked once from the pixel nearest start, first heading toward `toward`.

    The loop is cut at the start pixel; the walk is the longest of the shortest paths between
    the start's neighbours with the start (and the shortcuts between its neighbours) removed.
    """
    pix = np.argwhere(skel)
    if len(pix) < 8:
        return np.empty((0, 2), np.int64)
    s = tuple(int(v) for v in pix[np.argmin(np.linalg.norm(pix - np.asarray(start), axis=1))])
    cut = skel.copy()
    cut[s] = False
    g, gpix = _graph(cut)
    lookup = {tuple(p): i for i, p in enumerate(gpix)}
    gates = [lookup[(s[0] + dr, s[1] + dc)] for dr, dc in _OFFSETS
             if (s[0] + dr, s[1] + dc) in lookup]
    if len(gates) < 2:
        return np.empty((0, 2), np.int64)
    csr = g.tocsr().tolil()
    for a in gates:
        for b in gates:
            csr[a, b] = 0
    csr = csr.tocsr()
    csr.eliminate_zeros()
    dist, pred = dijkstra(csr, indices=gates, return_predecessors=True)
    sub = dist[:, gates]
    sub[~np.isfinite(sub)] = -1
    a, b = (int(i) for i in np.unravel_index(int(np.argmax(sub)), sub.shape))
    if sub[a, b] <= 0:
        return np.empty((0, 2), np.int64)
    order = [gates[b]]
    while order[-1] != gates[a]:
        order.append(pred[a][order[-1]])
    path = np.vstack([np.array([s]), gpix[order[::-1]]])
    quarter = max(1, len(path) // 4)
    toward_arr = np.asarray(toward, dtype=float)
    head = np.linalg.norm(path[1:quarter + 1] - toward_arr, axis=1).min()
    tail = np.linalg.norm(path[-quarter:] - toward_arr, axis=1).min()
    if tail < head:
        path = np.vstack([path[:1], path[1:][::-1]])
    return path


def extend_to_mask(path: np.ndarray, mask: np.ndarray, lookback: int = 6,
                   retract: float = 0.0) -> np.ndarray:
    """Extend both ends of an ordered (N,2) row, col path to the mask's tip, along its middle.

    Thinning stops a rope's skeleton short of each tip; this restores it. A straight step
    along the end tangent is not enough: on a band lying near 45 degrees the thinning ate
    26 px of a flat-cut end, and a tangent a few degrees out left the band through its side
    14 px (17 mm) before the tip. So each half-pixel step is re-centred across the band
    (the middle of the mask's run along the normal) and the direction follows the steps,
    until the run narrows to 0.6 of its width (a tip cut at a slant would pull the middle
    sideways along the cut).
    A rope's silhouette ends one radius past its last centreline point (the rounded cap),
    so pass `retract` = the radius in pixels to stop there.
    """
    if len(path) < lookback + 1:
        return path.astype(float)
    pts = path.astype(float)
    h, w = mask.shape

    def inside(q: np.ndarray) -> bool:
        r, c = round(float(q[0])), round(float(q[1]))
        return 0 <= r < h and 0 <= c < w and bool(mask[r, c])

    def half_run(q: np.ndarray, n: np.ndarray, reach: float) -> float:
        t = 0.0
        while t < reach and inside(q + (t + 0.5) * n):
            t += 0.5
        return t

    def grow(end: np.ndarray, before: np.ndarray) -> np.ndarray:
        """The traced points past `end`, a pixel apart (one jump would be bent back by the
        path's smoothing), the last one `retract` short of the tip."""
        d = end - before
        d /= np.linalg.norm(d) + 1e-12
        reach = float(np.linalg.norm(end - before)) + 10.0  # wider than any rope here
        p = end.copy()
        trace = [p]
        width: float | None = None
        for _ in range(400):
            q = p + 0.5 * d
            if not inside(q):
                break
            n = np.array([-d[1], d[0]])
            right, left = half_run(q, n, reach), half_run(q, -n, reach)
            if width is None:
                width = right + left
            elif right + left < 0.6 * width:
                break  # the band narrows: the tip, crossed at a slant (do not slide along it)
            q = q + 0.5 * (right - left) * n
            step = q - p
            if float(np.linalg.norm(step)) < 1e-9:
                break
            d = 0.7 * d + 0.3 * step / float(np.linalg.norm(step))
            d /= float(np.linalg.norm(d))
            p = q
            trace.append(p)
        line = np.array(trace)
        along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0),
                                                                axis=1))])
        stop = max(float(along[-1]) - retract, 0.0)
        if stop < 1.0:
            return np.empty((0, 2))
        keep = np.arange(1.0, stop, 1.0)
        marks = np.append(keep, stop) if not len(keep) or keep[-1] < stop else keep
        return np.column_stack([np.interp(marks, along, line[:, 0]),
                                np.interp(marks, along, line[:, 1])])

    head = grow(pts[0], pts[min(lookback, len(pts) - 1)])
    tail = grow(pts[-1], pts[max(-lookback - 1, -len(pts))])
    return np.vstack([head[::-1], pts, tail])
