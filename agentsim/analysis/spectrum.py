"""The second largest singular value of a weight matrix, dense or sparse, at any size.

Section III's rates are ``sigma_a = sigma_2(W_a)`` and ``delta_C = max_k sigma_2(V(k))``.
A dense SVD is exact but cubic: minutes for the 12,500 x 12,500 ``V`` of a
1,000,000-agent network.  Beyond :data:`DENSE_LIMIT` rows,
:func:`second_singular_value` uses LAPACK's banded eigensolver for symmetric
matrices of a narrow band (rings, paths) and ARPACK otherwise, from a fixed
start vector so that a run repeats.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import reverse_cuthill_mckee

__all__ = ["BAND_LIMIT", "DENSE_LIMIT", "SINGULAR_TOLERANCE", "START_SEED", "second_singular_value"]

#: Singular values at most this are 0: ``V = J/r`` has ``sigma_2 = 0`` exactly, but
#: rounding gives ~1e-16, and ``1 - delta^(1/tau)`` would turn that into ``beta_max ~ 0.97``.
SINGULAR_TOLERANCE = 1e-12
#: Matrices with at most this many rows get a dense SVD in :func:`second_singular_value`
#: (cubic time: about 0.4 s at this size on 2 cores); larger ones the sparse methods of
#: :func:`_large_second`.
DENSE_LIMIT = 1000
#: Widest band (after reverse Cuthill-McKee) for which a large symmetric matrix's
#: eigenvalues come from LAPACK's banded solver, ``O(n^2 b)``; wider ones go to ARPACK.
BAND_LIMIT = 8
#: Seed of ARPACK's start vector: the same vector every run, so the same result.
START_SEED = 0


def second_singular_value(m: np.ndarray | sp.csr_array, dense_limit: int = DENSE_LIMIT) -> float:
    """Second largest singular value of a square matrix; 0 for size <= 1 or below the tolerance.

    ``m`` is dense or sparse.  Up to ``dense_limit`` rows it is a dense SVD;
    beyond, :func:`_large_second`: the same value, to about ``1e-12``, without
    the SVD's cubic time and quadratic memory.

    >>> import networkx as nx
    >>> from agentsim.network.weights import metropolis_weights
    >>> round(second_singular_value(metropolis_weights(nx.path_graph(3))), 12)
    0.666666666667
    >>> second_singular_value(np.full((3, 3), 1 / 3)), second_singular_value(np.ones((1, 1)))
    (0.0, 0.0)
    """
    n = m.shape[0]
    if n <= 1:
        return 0.0
    if n > dense_limit:
        s = _large_second(sp.csr_array(m).astype(float))
    else:
        dense = np.asarray(m, dtype=float) if isinstance(m, np.ndarray) else m.toarray()
        s = float(np.linalg.svd(dense, compute_uv=False)[1])
    return 0.0 if s <= SINGULAR_TOLERANCE else s


def _large_second(m: sp.csr_array) -> float:
    """``sigma_2(m)`` without a dense SVD (``m`` square, at least 2 x 2).

    A symmetric ``m`` (every ``V`` and ``W_a`` under Assumptions 1-2) has
    singular values ``|lambda|``, and the second largest is among its two
    largest and two smallest eigenvalues.  When reverse Cuthill-McKee brings
    it to a band of at most :data:`BAND_LIMIT` (rings, paths), LAPACK's banded
    eigensolver gives those four, exactly to rounding and with no iteration.
    Otherwise ARPACK's Lanczos (:func:`~scipy.sparse.linalg.eigsh`) finds the
    two of largest magnitude; a matrix that is not symmetric (``weights =
    "paper"`` on an irregular graph) goes to :func:`~scipy.sparse.linalg.svds`,
    Lanczos on ``m^T m``.  Both start from the same fixed vector
    (:data:`START_SEED`), so a run repeats; should ARPACK not converge, the
    dense SVD decides.
    """
    n = m.shape[0]
    symmetric = abs(m - m.T).max() == 0.0
    if symmetric:
        band = _band(m)
        if band is not None:
            return _band_second(band)
    if n <= 3:  # too small for ARPACK with k = 2, and trivially cheap
        return float(np.linalg.svd(m.toarray(), compute_uv=False)[1])
    v0 = np.random.default_rng(START_SEED).standard_normal(n)
    try:
        if symmetric:
            top = spla.eigsh(m, k=2, which="LM", v0=v0, tol=0.0, return_eigenvectors=False)
            return float(np.min(np.abs(top)))
        return float(np.min(spla.svds(m, k=2, v0=v0, tol=0.0, return_singular_vectors=False)))
    except spla.ArpackNoConvergence:
        return float(np.linalg.svd(m.toarray(), compute_uv=False)[1])


def _band(m: sp.csr_array) -> np.ndarray | None:
    """``m`` (symmetric) permuted by reverse Cuthill-McKee, in LAPACK's upper band storage.

    None when the band is wider than :data:`BAND_LIMIT`.
    """
    order = reverse_cuthill_mckee(m, symmetric_mode=True)
    p = sp.coo_array(m[order][:, order])
    upper = p.row <= p.col
    rows, cols, vals = p.row[upper], p.col[upper], p.data[upper]
    width = int((cols - rows).max(initial=0))
    if width > BAND_LIMIT:
        return None
    band = np.zeros((width + 1, m.shape[0]))
    band[width + rows - cols, cols] = vals
    return band


def _band_second(band: np.ndarray) -> float:
    """Second largest ``|lambda|`` of a symmetric matrix in upper band storage."""
    n = band.shape[1]
    ends = [(0, min(1, n - 1))] + ([(max(2, n - 2), n - 1)] if n > 2 else [])
    vals = [sla.eig_banded(band, eigvals_only=True, select="i", select_range=r) for r in ends]
    return float(np.sort(np.abs(np.concatenate(vals)))[-2])


#: Entries above this are scaled before squaring or decomposing (their squares overflow).
