"""Suite-wide set-up: a non-interactive matplotlib backend and hypothesis profiles.

Property tests run a bounded number of examples in ``make test`` (profile
"ci"); ``make fuzz`` sets ``HYPOTHESIS_PROFILE=fuzz`` and each property test
multiplies its example count by 20 (``FUZZ = 20 if ... == "fuzz" else 1`` at
the top of the module).
"""

import os

import matplotlib
from hypothesis import settings

matplotlib.use("Agg")

settings.register_profile("ci", deadline=None)
settings.register_profile("fuzz", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
