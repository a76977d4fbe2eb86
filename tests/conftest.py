"""Shared fixtures and Hypothesis settings."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

# A deterministic profile on CI (no flaky database, bounded time); more examples locally on demand.
settings.register_profile("ci", max_examples=60, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", max_examples=200, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)


@pytest.fixture
def robot():
    from omniadapt import paper_robot

    return paper_robot()


@pytest.fixture
def ctrl_c():
    """SIGINT raises KeyboardInterrupt during the test, also when the suite was started with SIGINT ignored (in
    the background): the in-process tests that raise it need Python's own handler in place."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)
