"""Hypothesis profiles for tests/test_fuzz.py: ``ci`` (the default, under a minute on 2 cores)
and ``long`` (for local hunting: ``pytest tests/test_fuzz.py --hypothesis-profile long``)."""

from __future__ import annotations

from hypothesis import HealthCheck, settings

_COMMON = {"deadline": None, "database": None,
           "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large,
                                     HealthCheck.filter_too_much]}
# ci: a fixed seed, so a CI run is reproducible and its budget steady.
settings.register_profile("ci", max_examples=150, derandomize=True, **_COMMON)
settings.register_profile("long", max_examples=1000, **_COMMON)
settings.load_profile("ci")
