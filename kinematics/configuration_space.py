"""A robot's configuration space, batched: moving along it and combining configurations.

Where every joint has one coordinate per degree of freedom (nq = nv) the
configurations form a vector space and both operations are plain
arithmetic; otherwise (a free-flyer's quaternion) they go through
Pinocchio's ``integrate`` and ``difference``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from cablekit.arrays import FloatArray

__all__ = ["ConfigurationSpace"]


class ConfigurationSpace:
    """The configurations of one Pinocchio model, as batches ``(n, nq)``.

    Args:
        model: The Pinocchio model.
    """

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        #: every joint has one coordinate per degree of freedom: q + dq is exact
        self.vector_space = model.nq == model.nv and all(
            model.joints[j].nq == 1 for j in range(1, model.njoints)
        )

    def integrate(self, qs: FloatArray, dq: FloatArray) -> FloatArray:
        """``qs`` ``(n, nq)`` moved by the tangent steps ``dq`` ``(n, nv)``."""
        if self.vector_space:
            return qs + dq
        model = self.model
        return np.array([pin.integrate(model, q, d) for q, d in zip(qs, dq)])

    def combine(self, qs: FloatArray, w: FloatArray) -> FloatArray:
        """Affine combinations ``sum_j w_j q_j`` ``(n, nq)`` of configurations ``(n, k, nq)``.

        ``w`` ``(n, k)`` sums to 1 per row; off a vector space, the
        combination of the tangent vectors from the first configuration.
        """
        if self.vector_space:
            return np.asarray(np.einsum("nj,njk->nk", w, qs))
        model = self.model
        out = np.empty((len(qs), model.nq))
        for r, (row, wr) in enumerate(zip(qs, w)):
            dq = np.zeros(model.nv)
            for c, qk in zip(wr[1:], row[1:]):
                dq += c * pin.difference(model, row[0], qk)
            out[r] = pin.integrate(model, row[0], dq)
        return out
