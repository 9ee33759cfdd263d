"""Helpers shared by test files of several folders."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from contextlib import contextmanager

from insectdyn.aero import register_model, unregister_model


@contextmanager
def registered(models: Mapping[str, type]) -> Iterator[None]:
    """The user's one ``register_model`` call per model, undone afterwards, so that other tests
    see the built-in registry only."""
    for name, cls in models.items():
        register_model(name, cls)
    try:
        yield
    finally:
        for name in models:
            unregister_model(name)
