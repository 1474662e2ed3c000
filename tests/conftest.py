"""Suite-wide set-up: a non-interactive matplotlib backend, hypothesis profiles, robots.

Property tests run a bounded number of examples in ``make test`` (profile
"ci", 100 per test unless a test says otherwise); ``make fuzz`` sets
``HYPOTHESIS_PROFILE=fuzz``: 2000 per test, and a test with its own count
multiplies it by 20 (``FUZZ = 20 if ... == "fuzz" else 1`` in its module).
"""

import os

import matplotlib
import pytest
from hypothesis import settings

import cablekit

matplotlib.use("Agg")

settings.register_profile("ci", max_examples=100, deadline=None)
settings.register_profile("fuzz", max_examples=2000, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


# The bundled robots, loaded once per test module (a module may change its copy).


@pytest.fixture(scope="module")
def cdpr():
    return cablekit.load_robot("cdpr6")


@pytest.fixture(scope="module")
def cogiro():
    return cablekit.load_robot("cogiro8")


@pytest.fixture(scope="module")
def arm():
    return cablekit.load_robot("arm8")
