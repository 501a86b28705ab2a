"""Cognition tests run their BLAS on one thread: ``pytest -n 2`` on two cores would otherwise
oversubscribe the CPUs (OpenBLAS threads spin while the other worker holds the core)."""

from __future__ import annotations

import pytest
from threadpoolctl import threadpool_limits


@pytest.fixture(autouse=True)
def _one_blas_thread():
    with threadpool_limits(1):
        yield
