"""The wave kernel signature (Aubry, Schlickmann & Cremers 2011) from eigenpairs: arrays in, arrays out.

``WKS(x, e) = sum_k phi_k(x)^2 exp(-(e - log lambda_k)^2 / (2 sigma^2)) / C(e)`` with
``C(e) = sum_k exp(-(e - log lambda_k)^2 / (2 sigma^2))`` (the authors' normalization: each
energy's column divided by the sum of its weights). The authors' released code samples the
log-energies as ``linspace(log lambda_2, log lambda_max / 1.02, n)`` and takes
``sigma = wks_variance * (e_2 - e_1)``; it keeps the constant eigenpair with its eigenvalue
clamped to ``1e-6`` (a negligible weight).
"""

from __future__ import annotations

import numpy as np

EIGENVALUE_FLOOR = 1e-6
"""The authors' clamp ``log(max(lambda, 1e-6))``: keeps the zero eigenvalue's log finite."""


def log_energies(values: np.ndarray, n_energies: int, e_max_divisor: float = 1.02) -> np.ndarray:
    """The authors' energy grid: ``linspace(log lambda_2, log(lambda_max) / e_max_divisor, n)``.

    ``values`` ascending, ``values[0]`` the (near-)zero eigenvalue of the constant eigenfunction.
    """
    values = np.asarray(values, dtype=np.float64).ravel()
    if values.size < 3:
        raise ValueError(f"the WKS needs at least 3 eigenpairs, got {values.size}")
    if n_energies < 2:
        raise ValueError(f"the WKS needs at least 2 energies, got {n_energies}")
    log_e = np.log(np.maximum(values, EIGENVALUE_FLOOR))
    return np.linspace(log_e[1], log_e.max() / e_max_divisor, n_energies)


def energy_weights(values: np.ndarray, energies: np.ndarray, sigma: float,
                   include_constant: bool = True) -> np.ndarray:
    """Band-pass weights ``(E, K)``: ``exp(-(e - log lambda_k)^2 / (2 sigma^2))``; column 0 zero unless ``include_constant``."""
    if not sigma > 0:
        raise ValueError(f"sigma must be positive, got {sigma}")
    log_e = np.log(np.maximum(np.asarray(values, dtype=np.float64).ravel(), EIGENVALUE_FLOOR))
    weights = np.exp(-((np.asarray(energies, dtype=np.float64)[:, None] - log_e[None, :]) ** 2) / (2.0 * sigma**2))
    if not include_constant:
        weights[:, 0] = 0.0
    return weights


def wave_kernel_signature(values: np.ndarray, vectors: np.ndarray, energies: np.ndarray, sigma: float,
                          normalize: bool = True, include_constant: bool = True,
                          block_rows: int = 16384) -> np.ndarray:
    """WKS ``(n, E)`` of every row of ``vectors`` ``(n, K)`` (M-orthonormal eigenvectors) at log-energies ``energies``.

    ``normalize`` divides each energy's column by the sum of its weights (the authors' ``C(e)``).
    Rows are processed in blocks of ``block_rows`` to bound memory.
    """
    values = np.asarray(values, dtype=np.float64).ravel()
    vectors = np.asarray(vectors, dtype=np.float64)
    if vectors.ndim != 2 or vectors.shape[1] != values.size:
        raise ValueError(f"eigenvectors {vectors.shape} do not match {values.size} eigenvalues")
    weights = energy_weights(values, energies, sigma, include_constant)  # (E, K)
    out = np.empty((vectors.shape[0], weights.shape[0]))
    for lo in range(0, vectors.shape[0], block_rows):
        block = vectors[lo : lo + block_rows]
        out[lo : lo + block_rows] = (block * block) @ weights.T
    if normalize:
        out /= weights.sum(axis=1)[None, :]
    return out
