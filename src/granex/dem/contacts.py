"""Contacts of a packing of disks: overlaps, coordination, packing fraction (pure NumPy/SciPy).

Independent of LAMMPS: these read positions and radii only, so they check the simulation from
outside. Periodic in x with period ``width``; open in y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

__all__ = ["Contacts", "find_contacts", "area_fraction", "surface_height"]


@dataclass(frozen=True)
class Contacts:
    """Overlapping pairs of disks.

    Attributes
    ----------
    i, j : ndarray of int, shape (n_contacts,)
        Indices of the two disks, ``i < j``.
    overlap : ndarray, shape (n_contacts,)
        ``r_i + r_j - |x_i - x_j|`` [m], > 0.
    midpoint_y : ndarray, shape (n_contacts,)
        Height of the contact point [m].
    """

    i: NDArray[np.int64]
    j: NDArray[np.int64]
    overlap: NDArray[np.float64]
    midpoint_y: NDArray[np.float64]

    def count(self, n: int) -> NDArray[np.int64]:
        """Number of contacts of each of ``n`` disks, shape (n,)."""
        return (np.bincount(self.i, minlength=n) + np.bincount(self.j, minlength=n)).astype(
            np.int64)


def find_contacts(xy: NDArray, radius: NDArray, width: float) -> Contacts:
    """All overlapping pairs of disks.

    Parameters
    ----------
    xy : ndarray, shape (n, 2)
        Centres [m]; x is wrapped into ``[0, width)``.
    radius : ndarray, shape (n,)
        Radii [m].
    width : float
        Period in x [m].
    """
    xy = np.asarray(xy, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)
    x = np.mod(xy[:, 0], width)
    x[x >= width] = 0.0  # a centre a hair below 0 (LAMMPS wraps only when it re-neighbours)
    y = xy[:, 1] - xy[:, 1].min()
    span = float(y.max()) + 4.0 * float(r.max()) + 1.0
    tree = cKDTree(np.column_stack([x, y]), boxsize=[width, span])
    pairs = tree.query_pairs(2.0 * float(r.max()), output_type="ndarray")
    if pairs.size == 0:
        empty = np.zeros(0)
        return Contacts(np.zeros(0, np.int64), np.zeros(0, np.int64), empty, empty)
    i, j = pairs[:, 0], pairs[:, 1]
    dx = x[j] - x[i]
    dx -= width * np.round(dx / width)
    dy = xy[j, 1] - xy[i, 1]
    dist = np.hypot(dx, dy)
    ov = r[i] + r[j] - dist
    keep = ov > 0
    i, j, ov, dist, dy = i[keep], j[keep], ov[keep], dist[keep], dy[keep]
    # contact point: on the line of centres, r_i - overlap/2 from i
    mid_y = xy[i, 1] + dy * (r[i] - 0.5 * ov) / dist
    order = np.lexsort((j, i))
    return Contacts(i[order].astype(np.int64), j[order].astype(np.int64), ov[order],
                    mid_y[order])


def area_fraction(xy: NDArray, radius: NDArray, width: float, y_range: tuple[float, float],
                  exclude: tuple[float, float, float] | None = None,
                  resolution: int = 400) -> float:
    """Fraction of the band ``y_range`` covered by disks, on a grid of points.

    Parameters
    ----------
    xy, radius, width
        As in :func:`find_contacts`.
    y_range : (float, float)
        The band [m].
    exclude : (x, y, R), optional
        A circle left out of both the covered and the total area (the probe).
    resolution : int
        Grid points across the width (the same spacing in y).
    """
    y0, y1 = y_range
    h = width / resolution
    gx = (np.arange(resolution) + 0.5) * h
    gy = np.arange(y0 + 0.5 * h, y1, h)
    px, py = np.meshgrid(gx, gy)
    pts = np.column_stack([px.ravel(), py.ravel()])
    if exclude is not None:
        ex, ey, er = exclude
        dx = pts[:, 0] - ex
        dx -= width * np.round(dx / width)
        pts = pts[np.hypot(dx, pts[:, 1] - ey) > er]
    x = np.mod(np.asarray(xy)[:, 0], width)
    ymin = min(float(np.min(xy[:, 1])), y0) - 1.0
    span = max(float(np.max(xy[:, 1])), y1) - ymin + 1.0
    tree = cKDTree(np.column_stack([x, xy[:, 1] - ymin]), boxsize=[width, span])
    shifted = np.column_stack([pts[:, 0], pts[:, 1] - ymin])
    # the disk covering a point is among its nearest centres: at most a few centres lie
    # within one grain radius of any point of a packing of non-interpenetrating disks
    k = min(8, len(x))
    dist, idx = tree.query(shifted, k=k)
    dist, idx = np.atleast_2d(dist.T).T, np.atleast_2d(idx.T).T
    covered = np.any(dist < np.asarray(radius)[idx], axis=1)
    return float(covered.mean())


def surface_height(xy: NDArray, radius: NDArray, width: float, bin_width: float) -> float:
    """Mean over x-bins of the highest disk top ``y + r`` in each bin [m]."""
    x = np.mod(np.asarray(xy)[:, 0], width)
    nb = max(1, int(round(width / bin_width)))
    b = np.minimum((x / width * nb).astype(int), nb - 1)
    top = np.full(nb, -np.inf)
    np.maximum.at(top, b, xy[:, 1] + radius)
    top = top[np.isfinite(top)]
    return float(top.mean())
