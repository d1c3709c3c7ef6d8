"""Shape-context keys of the Harris 3D detector, shared by H1, H2 and H3 on one shape.

:class:`LocalQuadrics` holds the neighbourhoods, PCA frames and quadric fits, :class:`HarrisResponse`
the response of every vertex, so H2 and H3, which differ only in their selection, compute the
response once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shrecbench.core import Key, ShapeContext

from . import kernels


@dataclass(frozen=True)
class LocalQuadrics(Key):
    """The local quadric fits of every vertex and the base ``sigma(x)`` of its Gaussian window.

    ``size`` is ``delta`` as a fraction of the bounding-box diagonal (adaptive) or the ring
    count ``k`` (rings); ``sigma(x)`` is ``delta / rho(x)`` (adaptive, the paper) or
    ``d(x, R_k(x)) / k`` (rings). The value is ``(QuadricFits, sigma)``.
    """

    neighbourhood: str
    size: float
    max_rings: int
    window_center: str

    def compute(self, ctx: ShapeContext) -> tuple[kernels.QuadricFits, np.ndarray]:
        if self.neighbourhood == "adaptive":
            delta, max_k = self.size * ctx.bbox_diagonal, self.max_rings
        else:
            delta, max_k = np.inf, int(self.size)
        grown = kernels.grow_neighbourhoods(ctx.adjacency, ctx.mesh.vertices, delta, max_k)
        reach = delta if self.neighbourhood == "adaptive" else grown.outer
        return kernels.fit_quadrics(grown.moments, self.window_center), reach / np.maximum(grown.rho, 1)


@dataclass(frozen=True)
class HarrisResponse(Key):
    """The Harris response of every vertex; ``-inf`` where the neighbourhood has under 6 points."""

    quadrics: LocalQuadrics
    harris_k: float
    sigma_scale: float
    normalization: str

    def compute(self, ctx: ShapeContext) -> np.ndarray:
        fits, sigma = ctx.get(self.quadrics)
        sigma = self.sigma_scale * sigma
        a, b, c = kernels.structure_tensor(fits.coefficients, sigma)
        mass = kernels.window_mass(sigma, self.normalization)
        response = kernels.harris_response(mass * a, mass * b, mass * c, self.harris_k)
        response[~fits.valid] = -np.inf
        return response
