"""The tolerances and sizes of the inverse-dynamics solves."""

from __future__ import annotations

#: Default relative equilibrium tolerance of the nonlinear solves [-].
CATENARY_TOL = 1e-10
#: Relative residual a linear (straight-cable) solve must meet [-].
LINEAR_TOL = 1e-9
#: Bound tolerance relative to max(1, |bound|) [-].
BOUND_TOL = 1e-9
#: Samples solved together; larger batches go in chunks of this size (memory).
CHUNK = 4096
#: Newton / sequential-QP iterations per sample unless told otherwise.
MAX_ITERATIONS = 50
