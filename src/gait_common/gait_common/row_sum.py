"""A sum over the rows of a 2-D array in row order: the batch cores' sums over harmonics and kernels.

The scalar cores sum a handful of terms in a Python loop, ``total = 0.0; total += x_i``; their batch
forms hold the terms of N subjects as rows of a (terms, N) array and must add them in the same
order to give the same bits. ``np.add.reduce(a, axis=0, initial=0.0)`` does that, row by row,
for any N > 1; for a single column numpy sums pairwise, which groups 8 or more terms differently,
so that case is summed here row by row.
"""

from __future__ import annotations

import numpy as np

__all__ = ["row_sum"]


def row_sum(a: np.ndarray) -> np.ndarray:
    """0.0 + a[0] + a[1] + ... + a[-1], left to right, for each column of the 2-D array ``a``."""
    if a.shape[1] > 1 or a.shape[0] < 8:
        return np.add.reduce(a, axis=0, initial=0.0)
    total = 0.0 + a[0]
    for row in a[1:]:
        total = total + row
    return total
