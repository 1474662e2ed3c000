"""The array types of the package's signatures (ground layer: imports nothing of cablekit).

Every module annotates with these names, so a reader learns them once:
:data:`FloatArray` for numbers (SI units, stated per argument), :data:`BoolArray`
for masks and :data:`IntArray` for indices and counts.
"""

import numpy as np
from numpy.typing import NDArray

#: Float64 array of any shape.
FloatArray = NDArray[np.float64]
#: Boolean array of any shape.
BoolArray = NDArray[np.bool_]
#: Integer array (platform ``int``) of any shape.
IntArray = NDArray[np.int_]

__all__ = ["BoolArray", "FloatArray", "IntArray"]
