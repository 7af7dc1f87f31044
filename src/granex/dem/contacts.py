"""Contacts of a packing of disks or spheres: overlaps, coordination, packing fraction (pure
NumPy/SciPy).

Independent of LAMMPS: these read positions and radii only, so they check the simulation from
outside. Positions have shape (n, 2) (disks: x periodic, y up) or (n, 3) (spheres: x and y
periodic, z up); every axis but the last is periodic with period ``width``, the last is open.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

__all__ = ["Contacts", "find_contacts", "area_fraction", "volume_fraction", "surface_height"]


@dataclass(frozen=True)
class Contacts:
    """Overlapping pairs of disks or spheres.

    Attributes
    ----------
    i, j : ndarray of int, shape (n_contacts,)
        Indices of the two disks, ``i < j``.
    overlap : ndarray, shape (n_contacts,)
        ``r_i + r_j - |x_i - x_j|`` [m], > 0.
    midpoint_height : ndarray, shape (n_contacts,)
        Height of the contact point (its last coordinate) [m].
    """

    i: NDArray[np.int64]
    j: NDArray[np.int64]
    overlap: NDArray[np.float64]
    midpoint_height: NDArray[np.float64]

    def count(self, n: int) -> NDArray[np.int64]:
        """Number of contacts of each of ``n`` disks, shape (n,)."""
        return (np.bincount(self.i, minlength=n) + np.bincount(self.j, minlength=n)).astype(
            np.int64)


def find_contacts(xy: NDArray, radius: NDArray, width: float) -> Contacts:
    """All overlapping pairs of disks (positions (n, 2)) or spheres (positions (n, 3)).

    Parameters
    ----------
    xy : ndarray, shape (n, 2) or (n, 3)
        Centres [m]; the horizontal coordinates (all but the last) are wrapped into
        ``[0, width)``.
    radius : ndarray, shape (n,)
        Radii [m].
    width : float
        Period of the horizontal axes [m].
    """
    xy = np.asarray(xy, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)
    h = np.mod(xy[:, :-1], width)
    h[h >= width] = 0.0  # a centre a hair below 0 (LAMMPS wraps only when it re-neighbours)
    z = xy[:, -1] - xy[:, -1].min()
    span = float(z.max()) + 4.0 * float(r.max()) + 1.0
    boxsize = [width] * h.shape[1] + [span]
    tree = cKDTree(np.column_stack([h, z]), boxsize=boxsize)
    pairs = tree.query_pairs(2.0 * float(r.max()), output_type="ndarray")
    if pairs.size == 0:
        empty = np.zeros(0)
        return Contacts(np.zeros(0, np.int64), np.zeros(0, np.int64), empty, empty)
    i, j = pairs[:, 0], pairs[:, 1]
    dh = h[j] - h[i]
    dh -= width * np.round(dh / width)
    dz = xy[j, -1] - xy[i, -1]
    dist = np.sqrt(np.sum(dh * dh, axis=1) + dz * dz)
    ov = r[i] + r[j] - dist
    keep = ov > 0
    i, j, ov, dist, dz = i[keep], j[keep], ov[keep], dist[keep], dz[keep]
    # contact point: on the line of centres, r_i - overlap/2 from i
    mid = xy[i, -1] + dz * (r[i] - 0.5 * ov) / dist
    order = np.lexsort((j, i))
    return Contacts(i[order].astype(np.int64), j[order].astype(np.int64), ov[order],
                    mid[order])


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


def volume_fraction(xyz: NDArray, radius: NDArray, width: float,
                    z_range: tuple[float, float],
                    exclude: tuple[float, float, float, float] | None = None,
                    resolution: int = 64) -> float:
    """Fraction of the slab ``z_range`` of a box periodic in x and y covered by spheres, on a
    grid of points.

    Parameters
    ----------
    xyz : ndarray, shape (n, 3)
        Centres [m].
    radius : ndarray, shape (n,)
        Radii [m].
    width : float
        Period in x and y [m].
    z_range : (float, float)
        The slab [m].
    exclude : (x, y, R, z_min), optional
        A vertical cylinder of radius R about (x, y) above the height z_min, left out of both
        the covered and the total volume (the probe).
    resolution : int
        Grid points across each horizontal axis (the same spacing in z).
    """
    z0, z1 = z_range
    h = width / resolution
    g = (np.arange(resolution) + 0.5) * h
    gz = np.arange(z0 + 0.5 * h, z1, h)
    px, py, pz = np.meshgrid(g, g, gz, indexing="ij")
    pts = np.column_stack([px.ravel(), py.ravel(), pz.ravel()])
    if exclude is not None:
        ex, ey, er, ez = exclude
        d = pts[:, :2] - np.array([ex, ey])
        d -= width * np.round(d / width)
        inside = (np.hypot(d[:, 0], d[:, 1]) < er) & (pts[:, 2] > ez)
        pts = pts[~inside]
    xyz = np.asarray(xyz, dtype=np.float64)
    hxy = np.mod(xyz[:, :2], width)
    hxy[hxy >= width] = 0.0
    zmin = min(float(np.min(xyz[:, 2])), z0) - 1.0
    span = max(float(np.max(xyz[:, 2])), z1) - zmin + 1.0
    tree = cKDTree(np.column_stack([hxy, xyz[:, 2] - zmin]), boxsize=[width, width, span])
    shifted = np.column_stack([pts[:, :2], pts[:, 2] - zmin])
    k = min(12, len(xyz))
    dist, idx = tree.query(shifted, k=k)
    dist, idx = np.atleast_2d(dist.T).T, np.atleast_2d(idx.T).T
    covered = np.any(dist < np.asarray(radius)[idx], axis=1)
    return float(covered.mean())


def surface_height(xy: NDArray, radius: NDArray, width: float, bin_width: float) -> float:
    """Mean over horizontal bins (of ``bin_width`` along each horizontal axis) of the highest
    top ``height + r`` in each bin [m]; positions (n, 2) or (n, 3) as in :func:`find_contacts`."""
    xy = np.asarray(xy, dtype=np.float64)
    h = np.mod(xy[:, :-1], width)
    nb = max(1, int(round(width / bin_width)))
    b = np.minimum((h / width * nb).astype(int), nb - 1)
    flat = np.ravel_multi_index(tuple(b.T), (nb,) * h.shape[1])
    top = np.full(nb ** h.shape[1], -np.inf)
    np.maximum.at(top, flat, xy[:, -1] + radius)
    top = top[np.isfinite(top)]
    return float(top.mean())
