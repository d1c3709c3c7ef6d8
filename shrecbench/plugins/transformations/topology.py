"""Topology: welds between parts of the surface that are close in space but far apart along it."""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from shrecbench.core import Correspondence, Mesh, Param, ShapeContext, TransformedShape

from .common import check_strength, length_unit
from .isometry import bend
from .kernels import (
    SublevelSets,
    cast_rays,
    grow,
    match_face_corners,
    orientation_sign,
    rotation_matrices,
    unit_face_normals,
    weld_triangle_pairs,
)
from .keys import Landmarks, Protrusions

PARAMS = [
    Param("welds", int, 8, "welds per unit of strength (strength s makes up to s * welds)", low=1),
    Param("gap", float, 0.005,
          "welding distance per unit of strength, in units of sqrt(surface area): strength s welds corners at "
          "most s * gap apart (0.72 to 3.6 on michael1)", low=0, low_open=True),
    Param("bend_to_contact", bool, True,
          "if the shape has fewer such close parts than strength 1 needs, first bend a protrusion (as rigidly as "
          "possible) until it touches the rest of the shape, and weld there"),
    Param("min_distance", float, 0.02,
          "and more than this far apart along the surface, in units of sqrt(surface area) (2.9 on michael1), "
          "so that a crease or a fold is not welded", low=0),
    Param("min_ratio", float, 10.0,
          "a weld needs its corners to be more than min_ratio times their gap apart along the surface "
          "(edge-path distance, certified by a landmark lower bound)", low=1),
]
SUMMARY = "topology: facing triangles close in space but far along the surface welded together (a new handle each)"
VERSION = "1.1"
"""This class's algorithm version (in every shape's manifest entry): bump it when its output changes."""

def weld_candidates(vertices: np.ndarray, faces: np.ndarray, max_gap: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Facing triangle pairs across a gap: ``(face, facing face, gap)`` for every face whose outward
    normal ray from its centroid first hits, within ``max_gap``, a face turned towards it."""
    sign = orientation_sign(vertices, faces)
    normals = sign * unit_face_normals(vertices, faces)
    centroids = vertices[faces].mean(axis=1)
    offset = 1e-6 * float(np.ptp(vertices, axis=0).max())
    t_hit, hit = cast_rays(vertices, faces, centroids + offset * normals, normals)
    ok = (hit >= 0) & (t_hit < max_gap)
    source = np.flatnonzero(ok)
    target = hit[ok]
    facing = np.einsum("ij,ij->i", normals[source], normals[target]) < 0
    keep = facing & (target != source)
    return source[keep], target[keep], t_hit[source[keep]] + offset



def surface_distance_lower_bound(landmarks: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``max_l |D[l, a] - D[l, b]|`` for each pair (``inf`` if a landmark reaches one but not the other)."""
    da, db = landmarks[:, a], landmarks[:, b]
    with np.errstate(invalid="ignore"):
        gap = np.abs(da - db)
    gap[np.isnan(gap)] = 0.0  # both unreachable from this landmark: no information
    return gap.max(axis=0)


def _longest_edge(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    corners = vertices[faces]
    return np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max(axis=1)


def select_welds(
    vertices: np.ndarray, faces: np.ndarray, adjacency, landmarks: np.ndarray, wanted: int, max_gap: float,
    min_ratio: float, min_distance: float, rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``wanted`` welds: corner pairs ``(k, 3, 2)`` and the welded face pairs ``(k, 2)`` (see :class:`Topology`).

    The faces must be at most ``max_gap`` apart (along the normal ray from the centroid), their
    corners at most ``max_gap`` plus the longest edge of the two triangles (a coarse mesh has
    corners farther apart than its faces), and the corners more than ``min_ratio`` times their gap
    and more than ``min_distance`` apart along the surface (landmark lower bound).
    """
    source, target, _ = weld_candidates(vertices, faces, max_gap)
    corners = match_face_corners(vertices, faces[source], faces[target])  # (k, 3, 2)
    gaps = np.linalg.norm(vertices[corners[:, :, 0]] - vertices[corners[:, :, 1]], axis=2).max(axis=1)
    order = np.lexsort((rng.random(source.size), gaps))  # closest first, ties in random order
    source, target, corners, gaps = source[order], target[order], corners[order], gaps[order]
    bound = np.min(
        [surface_distance_lower_bound(landmarks, corners[:, i, 0], corners[:, i, 1]) for i in range(3)], axis=0
    ) if source.size else np.zeros(0)
    size = np.maximum(_longest_edge(vertices, faces[source]), _longest_edge(vertices, faces[target]))
    good = (gaps <= max_gap + size) & (bound > np.maximum(min_ratio * gaps, min_distance))
    source, target, corners = source[good], target[good], corners[good]
    blocked = np.zeros(vertices.shape[0], dtype=bool)
    chosen: list[int] = []
    for row in range(source.size):
        if len(chosen) >= wanted:
            break
        if blocked[corners[row].ravel()].any():
            continue
        chosen.append(row)
        region = np.zeros(vertices.shape[0], dtype=bool)
        region[corners[row].ravel()] = True
        blocked |= grow(adjacency, region, 1)
    rows = np.asarray(chosen, dtype=np.int64)
    return corners[rows], np.stack([source[rows], target[rows]], axis=1)


CONTACT_AXES = 12
"""Bending axes tried (evenly spaced around the limb) when bending a protrusion into contact."""
CONTACT_SAMPLE = 400
"""Vertices of the moving part checked for contact, at most."""


def bend_into_contact(
    null: Mesh, ctx: ShapeContext, rng: np.random.Generator, contact: float, band: float = 0.3
) -> tuple[np.ndarray, dict] | None:
    """Bend a random protrusion about its joint until it first comes within ``contact`` of the rest.

    For each protrusion (random order) and joint, rotations about ``CONTACT_AXES`` axes across
    the limb are swept in 2.5 degree steps up to 150 degrees; the smallest rotation that brings
    the rigid part of the limb within ``contact`` of the part that stays (beyond the bending
    zone, with a margin) is applied with :func:`~.isometry.bend`. ``None`` if no protrusion can
    touch anything.
    """
    from scipy.spatial import cKDTree

    protrusions, fields = ctx.get(Protrusions(band))
    v, f = null.vertices, null.faces
    angles = np.radians(np.arange(2.5, 150.1, 2.5))
    for index in rng.permutation(len(protrusions)).tolist():
        part, distance = protrusions[index], fields[index]
        for joint in [part.joints[i] for i in rng.permutation(len(part.joints)).tolist()]:
            moving = np.flatnonzero(distance < joint * (1 - band))
            still = distance > joint * (1 + 2 * band)
            if moving.size == 0 or not still.any():
                continue
            moving = moving[:: max(1, moving.size // CONTACT_SAMPLE)]
            pivot = SublevelSets(v, f, distance).boundary(joint).centroid
            limb = v[part.tip] - pivot
            limb /= np.linalg.norm(limb)
            helper = np.eye(3)[int(np.argmin(np.abs(limb)))]
            first = np.cross(limb, helper)
            first /= np.linalg.norm(first)
            second = np.cross(limb, first)
            tree = cKDTree(v[still])
            best: tuple[float, np.ndarray] | None = None
            offset = rng.uniform(0, np.pi / CONTACT_AXES)
            for k in range(CONTACT_AXES):
                phi = offset + 2 * np.pi * k / CONTACT_AXES
                axis = np.cos(phi) * first + np.sin(phi) * second
                turned = pivot + np.einsum("aij,nj->ani", rotation_matrices(axis, angles), v[moving] - pivot)
                near = tree.query(turned.reshape(-1, 3), distance_upper_bound=contact)[0].reshape(angles.size, -1)
                touching = np.flatnonzero(np.isfinite(near).any(axis=1))
                if touching.size and (best is None or angles[touching[0]] < best[0]):
                    best = (float(angles[touching[0]]), axis)
            if best is not None:
                angle, axis = best
                bent = bend(v, f, ctx.adjacency, distance, joint, band, angle, axis, iterations=20)
                return bent, {"tip": part.tip, "joint": float(joint), "angle_degrees": float(np.degrees(angle))}
    return None


class Topology:
    """Weld up to ``s * welds`` pairs of facing triangles at most ``s * gap`` apart.

    Candidates are faces whose outward normal ray meets another face turned towards it across
    the gap. They are tried closest first (so a stronger version keeps the welds of a weaker one
    where it can). A weld is made only if its corner pairs are within the welding distance (plus
    the triangles' size), its corners are certified to be more than ``min_ratio`` times their gap
    and more than ``min_distance`` apart along the surface (a lower bound from the distances to 32
    landmarks), and none of its corners is a corner of another weld or adjacent to one (so no
    edge ends up shared by four faces). Welding merges each corner pair into one vertex at its
    midpoint and deletes the two triangles: the surface stays a manifold (exact geodesics still
    run on it) with one more handle per weld, and geodesics now pass through the welds.
    ``to_null`` of a merged vertex is its first corner; ``from_null`` of both corners is it.

    A shape with (almost) no parts close in space and far apart along the surface (a bunny, a
    cow) offers fewer welds than strength 1 asks for. Then, with ``bend_to_contact``, at every
    strength a protrusion is first bent as rigidly as possible until it touches the rest of the
    shape (:func:`bend_into_contact`, recorded in ``info["bend"]``; the same bend at every
    strength, its random choices seeded by the shape's content hash), and the welds are made on
    the bent shape, at the contact and wherever else they fit.
    """

    non_invariance: ClassVar[dict[str, str]] = {
        "rigid-motion": "the bend into contact is seeded by the mesh's content hash and its axes start from a world "
                        "axis, so a moved shape is bent, and welded, elsewhere",
    }
    """Declared to the conformance kit (shrecbench.testing)."""

    def __init__(self, welds: int, gap: float, bend_to_contact: bool, min_distance: float, min_ratio: float):
        self.welds, self.gap, self.bend_to_contact = welds, gap, bend_to_contact
        self.min_distance, self.min_ratio = min_distance, min_ratio

    def _contact_poor(self, v: np.ndarray, f: np.ndarray, ctx: ShapeContext, landmarks: np.ndarray, unit: float) -> bool:
        """Whether the null shape offers fewer welds than strength 1 asks for (the same at every strength)."""
        corners, _ = select_welds(v, f, ctx.adjacency, landmarks, self.welds, self.gap * unit, self.min_ratio,
                                  self.min_distance * unit, np.random.default_rng(0))
        return corners.shape[0] < self.welds

    def apply(
        self, null: Mesh, strength: int, rng: np.random.Generator, ctx: ShapeContext, poses: Sequence[Mesh] = ()
    ) -> TransformedShape:
        s = check_strength(strength)
        wanted = s * self.welds
        unit = length_unit(ctx)
        max_gap = s * self.gap * unit
        v, f = null.vertices, null.faces
        landmarks = ctx.get(Landmarks())
        far = self.min_distance * unit
        info: dict = {}
        if self.bend_to_contact and self._contact_poor(v, f, ctx, landmarks, unit):
            # the same bend at every strength (seeded by the shape itself), so welds grow with the strength
            same = np.random.default_rng(int(null.content_hash[:16], 16))
            contact = bend_into_contact(null, ctx, same, contact=self.gap * unit)
            if contact is not None:
                v, info["bend"] = contact
        corners, face_pairs = select_welds(v, f, ctx.adjacency, landmarks, wanted, max_gap, self.min_ratio, far, rng)
        if corners.shape[0] == 0:
            raise ValueError(
                f"{null.name}: no two parts of the surface are within {max_gap:.3g} of each other and far apart "
                "along it, so nothing can be welded" + ("" if self.bend_to_contact else " (try bend_to_contact=True)")
            )
        welded = weld_triangle_pairs(v, f, corners, face_pairs)
        mesh = Mesh.from_arrays(welded.vertices, welded.faces, name=null.name)
        info.update({
            "welds": int(corners.shape[0]), "requested": wanted, "max_gap": max_gap,
            "pairs": corners.reshape(-1, 2),
            "welded_vertices": welded.from_null[corners[:, :, 0].ravel()],
        })
        return TransformedShape(mesh, Correspondence(welded.to_null, welded.from_null), info)
