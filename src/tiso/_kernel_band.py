r"""The banded normal matrix of the sparse path, in compiled code.

:class:`tiso._sparse_qp._Normal` factors :math:`A\,\mathrm{diag}(w)\,A^\top
+ \mu I` at every interior-point step. After its reverse Cuthill-McKee
ordering every column of A has its rows within the bandwidth u of each
other, so the matrix is a band, formed here straight from A's columns as
the transpose of LAPACK's upper band storage (whose transpose view is what
:func:`scipy.linalg.cholesky_banded` takes, without a copy): one pass over
each column's pairs of entries (at most 12 entries, 78 pairs, in 3D), with
nothing laid out beforehand.
"""

from __future__ import annotations

import numba


@numba.njit(cache=True, nogil=True, error_model="numpy")
def band_normal_matrix(indptr, indices, data, w, mu, abt):
    """A diag(w) A^T + mu I into abt, the transpose of LAPACK's upper band
    storage.

    Parameters
    ----------
    indptr, indices, data : ndarray
        A (m, s) in compressed sparse column form, each column's row
        indices sorted, every column within the bandwidth u.
    w : ndarray, shape (s,)
        Column weights.
    mu : float
        Shift added to the diagonal.
    abt : ndarray, shape (m, u + 1)
        Out: ``abt[k, u + i - k]`` = entry (i, k) for i <= k (zeroed
        first): its transpose is the band in LAPACK's (column-major) upper
        storage, with no copy.
    """
    m = abt.shape[0]
    u = abt.shape[1] - 1
    for k in range(m):
        for r in range(u + 1):
            abt[k, r] = 0.0
    for j in range(indptr.size - 1):
        lo, hi = indptr[j], indptr[j + 1]
        wj = w[j]
        for q in range(lo, hi):
            k = indices[q]
            x = wj * data[q]
            for p in range(lo, q + 1):
                abt[k, u + indices[p] - k] += x * data[p]
    for k in range(m):
        abt[k, u] += mu
