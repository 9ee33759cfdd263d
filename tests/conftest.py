"""Shared fixtures: the default hawkmoth model is loaded once per test session."""

import pytest

from insectdyn.model import load_model


@pytest.fixture(scope="session")
def hawkmoth():
    return load_model()
