"""open3d's ISS detector and FPFH descriptor on mesh vertices: arrays in, arrays out (lengths in mesh units).

open3d is imported when a kernel first runs, so importing the plugin (for ``shrecbench list``)
stays cheap.
"""

from __future__ import annotations

import numpy as np


def _point_cloud(vertices: np.ndarray, normals: np.ndarray | None = None):  # type: ignore[no-untyped-def]
    import open3d as o3d

    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.array(vertices, dtype=np.float64, order="C")))
    if normals is not None:
        cloud.normals = o3d.utility.Vector3dVector(np.array(normals, dtype=np.float64, order="C"))
    return cloud


def rows_of(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Index in ``vertices`` of each row of ``points`` by exact coordinate equality (the smallest if repeated).

    Raises ``ValueError`` if a point is not a vertex.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    vertices = np.asarray(vertices, dtype=np.float64)
    if points.size == 0:
        return np.zeros(0, dtype=np.int64)
    n = vertices.shape[0]
    _, inverse = np.unique(np.vstack([vertices, points]), axis=0, return_inverse=True)
    inverse = inverse.ravel()
    first = np.full(inverse.max() + 1, -1, dtype=np.int64)
    first[inverse[:n][::-1]] = np.arange(n)[::-1]  # reversed: the smallest index wins
    rows = first[inverse[n:]]
    if np.any(rows < 0):
        raise ValueError(f"{int((rows < 0).sum())} points are not vertices")
    return rows


def iss_keypoints(vertices: np.ndarray, salient_radius: float, non_max_radius: float,
                  gamma_21: float = 0.975, gamma_32: float = 0.975, min_neighbors: int = 5) -> np.ndarray:
    """Sorted vertex indices of open3d's ISS keypoints (Zhong 2009) of the point set ``vertices``."""
    import open3d as o3d

    keypoints = o3d.geometry.keypoint.compute_iss_keypoints(
        _point_cloud(vertices), salient_radius=float(salient_radius), non_max_radius=float(non_max_radius),
        gamma_21=float(gamma_21), gamma_32=float(gamma_32), min_neighbors=int(min_neighbors))
    return np.unique(rows_of(np.asarray(keypoints.points), vertices))


def fpfh(vertices: np.ndarray, normals: np.ndarray, radius: float, max_neighbors: int | None = None,
         rows: np.ndarray | None = None) -> np.ndarray:
    """FPFH ``(k, 33)`` (Rusu 2009, open3d) at ``rows`` (all vertices when None) from the given normals:
    three 11-bin histograms (alpha, phi, theta), concatenated.

    Neighbourhoods are all points within ``radius`` (Rusu's radius search); ``max_neighbors`` caps
    them at the nearest ones (open3d's hybrid search) when set. The histograms are always computed
    for every point and then selected: open3d 0.20's ``indices`` argument gives different values
    for some points than the full computation does.
    """
    import open3d as o3d

    if max_neighbors is None:
        search = o3d.geometry.KDTreeSearchParamRadius(float(radius))
    else:
        search = o3d.geometry.KDTreeSearchParamHybrid(float(radius), int(max_neighbors))
    feature = o3d.pipelines.registration.compute_fpfh_feature(_point_cloud(vertices, normals), search)
    histograms = np.asarray(feature.data, dtype=np.float64).T
    return histograms.copy() if rows is None else histograms[np.asarray(rows, dtype=np.int64).ravel()]
