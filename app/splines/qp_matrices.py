"""The sparse matrices the constrained QP and the phase-1 LP share (app.splines.working_set, app.splines.phase_one).

A working set's rows s_i d_i^T (B_I(u_j) X - target_j), the banded normal matrix in full, and both in
CasADi's sparse form.
"""

from __future__ import annotations

import casadi
import numpy as np
import scipy.sparse as sp

__all__ = ["band_to_sparse", "constraint_matrix", "to_casadi"]


def constraint_matrix(
    spans: np.ndarray,
    basis_t: np.ndarray,
    target: np.ndarray,
    directions: np.ndarray,
    scales: np.ndarray,
    n_interior: int,
    p: int,
) -> tuple[sp.csr_matrix, np.ndarray]:
    """Rows s_i d_i^T (B_I(u_j) X - target_j), as A x - c with x the internal control points by axis."""
    dim, m = directions.shape[1], len(spans)
    # Row i holds, for every axis c and basis a, column c (N - 1) + (span - p + a - 1) when that control
    # point is internal: built row by row in increasing column order (CSR), without sorting.
    index = (spans - p - 1)[:, None] + np.arange(p + 1)  # (m, p + 1)
    columns = (np.arange(dim)[None, :, None] * n_interior + index[:, None, :]).reshape(m, dim * (p + 1))
    values = (directions[:, :, None] * (basis_t.T * scales[:, None])[:, None, :]).reshape(m, dim * (p + 1))
    keep = np.tile((index >= 0) & (index < n_interior), (1, dim))
    indptr = np.r_[0, np.cumsum(keep.sum(axis=1))]
    matrix = sp.csr_matrix((values[keep], columns[keep], indptr), shape=(m, dim * n_interior))
    offset = scales * np.einsum("jc,jc->j", directions, target)
    return matrix, offset


def band_to_sparse(band: np.ndarray) -> sp.csc_matrix:
    """Upper banded storage (as for scipy.linalg.solveh_banded) to a full symmetric sparse matrix."""
    p, n = band.shape[0] - 1, band.shape[1]
    offsets = range(min(p, n - 1) + 1)  # a small system has fewer diagonals than the band
    diagonals = [band[p - k, k:] for k in offsets]
    upper = sp.diags(diagonals, list(offsets), shape=(n, n))
    if len(offsets) == 1:
        return upper.tocsc()
    lower = sp.diags(diagonals[1:], [-k for k in offsets[1:]], shape=(n, n))
    return (upper + lower).tocsc()


def to_casadi(matrix: sp.spmatrix) -> casadi.DM:
    """A scipy sparse matrix as a CasADi DM of the same sparsity (column-compressed, indices sorted)."""
    matrix = sp.csc_matrix(matrix)
    matrix.sort_indices()
    sparsity = casadi.Sparsity(matrix.shape[0], matrix.shape[1], matrix.indptr.tolist(), matrix.indices.tolist())
    return casadi.DM(sparsity, matrix.data.tolist())
