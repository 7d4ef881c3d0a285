"""Fixtures shared by every tier.  Helpers for building passes live in synthetic_passes.py."""

import pytest

import toon_core  # noqa: F401  (first: it points Numba's kernel cache at its folder before anything imports Numba)


@pytest.fixture
def synthetic_still_life():
    from toon_core.synthetic import still_life

    return still_life(160, 120)
