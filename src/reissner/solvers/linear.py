"""Direct linear solvers over a sparsity pattern computed once.

The pattern of the free-dof matrix comes from the element dof table. For chain-like numbering the matrix
is narrow-banded and a banded LU with partial pivoting (:mod:`reissner.solvers.banded`, LAPACK's ``gbtrf``
algorithm compiled with numba, in LAPACK's band layout) is the cheapest exact solver; for other topologies a
reverse Cuthill–McKee renumbering is tried first and SuperLU is used when the band stays wide. Element
matrices are scattered straight into the solver's storage with ``np.bincount`` over scatter indices fixed
at construction. The compiled Newton of :mod:`reissner.solvers.compiled_newton` writes into the same band
storage through :attr:`LinearSystem.band_dof`.
"""

from __future__ import annotations

import logging

import numpy as np
import numpy.linalg

from reissner.solvers.banded import gbtrf, gbtrs

__all__ = ["LinearSystem"]

log = logging.getLogger(__name__)


class LinearSystem:
    """Assemble and solve ``A x = b`` on ``n`` free dofs with a fixed pattern.

    elem_dofs [ne, k]: free-dof index of each element dof, −1 for a fixed one; or a list of such tables
    (element groups of different sizes, e.g. linear and higher-order elements): the pattern is their union
    and :meth:`assemble` then takes the groups' element matrices as one flat array, the concatenation of
    each group's ``Ke.ravel()`` in the order of the list. The diagonal is always in the pattern (lumped
    masses, springs). ``method``: "auto", "banded" or "sparse".
    """

    def __init__(self, elem_dofs: np.ndarray | list[np.ndarray], n: int, method: str = "auto"):
        if method not in ("auto", "banded", "sparse"):
            raise ValueError(f"method must be 'auto', 'banded' or 'sparse', got {method!r}")
        self.n = int(n)
        tables = [elem_dofs] if isinstance(elem_dofs, np.ndarray) else list(elem_dofs)
        rows = np.concatenate([np.repeat(t, t.shape[1], axis=1).ravel() for t in tables])
        cols = np.concatenate([np.tile(t, (1, t.shape[1])).ravel() for t in tables])
        keep = (rows >= 0) & (cols >= 0)
        self._elem_keep = np.flatnonzero(keep)  # positions in Ke.ravel() that enter the matrix
        rows, cols = rows[keep], cols[keep]
        diag = np.arange(self.n)
        all_r = np.concatenate([rows, diag])
        all_c = np.concatenate([cols, diag])

        perm = np.arange(self.n)
        band = int(np.abs(all_r - all_c).max()) if all_r.size else 0
        if self.n > 1 and band > 8:
            import scipy.sparse.csgraph  # here: importing scipy.sparse costs ≈ 0.25 s, `reissner check` none

            graph = scipy.sparse.coo_matrix((np.ones(all_r.size), (all_r, all_c)), shape=(self.n, self.n))
            rcm = scipy.sparse.csgraph.reverse_cuthill_mckee(graph.tocsr(), symmetric_mode=True)
            inv = np.empty_like(rcm)
            inv[rcm] = np.arange(self.n)
            band_rcm = int(np.abs(inv[all_r] - inv[all_c]).max())
            if band_rcm < band:
                perm, band = inv, band_rcm
        self._perm = perm  # new index of old dof i
        pr, pc = perm[all_r], perm[all_c]
        if method == "auto":
            # Banded LU costs ~ n·band² flops with no symbolic phase; past a few dozen SuperLU's fill-reducing
            # ordering wins. Chains of linear elements have band 5.
            method = "banded" if band <= 48 else "sparse"
        self.method = method
        self.bandwidth = band
        if method == "banded":
            # LAPACK layout AB(2kl+ku+1, n), column-major, kl = ku = band: A[i, j] at ab[j, 2·band + i − j]
            self._ab_shape = (self.n, 3 * band + 1)
            pos = pc * self._ab_shape[1] + (2 * band + pr - pc)
            self._size = self._ab_shape[0] * self._ab_shape[1]
            self._ipiv = np.zeros(self.n, dtype=np.int64)
        else:
            key = pc.astype(np.int64) * self.n + pr  # column-major: CSC order
            ukey, pos = np.unique(key, return_inverse=True)
            self._indices = (ukey % self.n).astype(np.int32)
            counts = np.bincount(ukey // self.n, minlength=self.n)
            self._indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
            self._size = ukey.size
            self._keys = ukey
        #: renumbered index of each free dof (the band's row/column), [n]
        self.band_dof = perm.astype(np.int64)
        self._pos_elem = pos[: rows.size]
        self._pos_diag = pos[rows.size :]
        self.n_factorizations = 0
        log.debug("linear system: n=%d, method=%s, bandwidth=%d", self.n, self.method, band)

    def positions(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Storage positions of the entries (rows[k], cols[k]) (free-dof indices), which must be in the
        pattern (any pair of dofs of one element, or a diagonal entry)."""
        pr, pc = self._perm[np.asarray(rows)], self._perm[np.asarray(cols)]
        if self.method == "banded":
            if np.any(np.abs(pr - pc) > self.bandwidth):
                raise ValueError("entry outside the band of the pattern")
            return pc * self._ab_shape[1] + (2 * self.bandwidth + pr - pc)
        key = pc.astype(np.int64) * self.n + pr
        pos = np.searchsorted(self._keys, key)
        if np.any(pos >= self._keys.size) or np.any(self._keys[np.minimum(pos, self._keys.size - 1)] != key):
            raise ValueError("entry outside the sparsity pattern")
        return pos

    def assemble(self, Ke: np.ndarray | None = None, diag: np.ndarray | None = None) -> np.ndarray:
        """Storage of ``Σ_e Ke + diag(diag)``; Ke [ne, k, k] element matrices (several groups: the flat
        concatenation, class docstring), diag [n] (free dofs)."""
        data = np.zeros(self._size)
        if Ke is not None:
            data += np.bincount(self._pos_elem, weights=Ke.reshape(-1)[self._elem_keep], minlength=self._size)
        if diag is not None:
            data[self._pos_diag] += diag
        return data

    def solve(self, data: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """Solve with the matrix in storage ``data`` for rhs [n]. A singular matrix raises
        ``numpy.linalg.LinAlgError`` (for either method)."""
        self.n_factorizations += 1
        b = np.empty(self.n)
        b[self._perm] = rhs
        if self.method == "banded":  # factorizes in place: ``data`` is overwritten, as LAPACK's gbsv does
            ab = data.reshape(self._ab_shape)
            info = gbtrf(ab, self.bandwidth, self.bandwidth, self._ipiv)
            if info > 0:
                raise numpy.linalg.LinAlgError(f"singular matrix: zero pivot at row {info - 1}")
            gbtrs(ab, self.bandwidth, self.bandwidth, self._ipiv, b)
            x = b
        else:
            import scipy.sparse.linalg

            A = scipy.sparse.csc_matrix((data, self._indices, self._indptr), shape=(self.n, self.n))
            try:
                x = scipy.sparse.linalg.splu(A).solve(b)
            except RuntimeError as exc:  # SuperLU: "Factor is exactly singular"
                raise numpy.linalg.LinAlgError(f"singular matrix: {exc}") from None
        return x[self._perm]

    def to_dense(self, data: np.ndarray) -> np.ndarray:
        """Dense matrix [n, n] in the original dof order (tests and small models only)."""
        if self.method == "banded":
            ab = data.reshape(self._ab_shape)
            A = np.zeros((self.n, self.n))
            for i in range(self.n):
                for j in range(max(0, i - self.bandwidth), min(self.n, i + self.bandwidth + 1)):
                    A[i, j] = ab[j, 2 * self.bandwidth + i - j]
        else:
            import scipy.sparse

            A = scipy.sparse.csc_matrix((data, self._indices, self._indptr), shape=(self.n, self.n)).toarray()
        return A[np.ix_(self._perm, self._perm)]
