"""A quick quasi-steady study run once, serially, as the reference of the resume and Dask
tests (3 speeds, ~5 s; without the inputs sections, ``--no-inputs``: their stored units are
tested by the quick paper study, tests/study/test_paper_study.py)."""

import shutil

import pytest

from insectdyn.cli import main

SPEEDS = ["0", "1", "2"]


def reproduce(out, *extra):
    """``insectdyn reproduce`` of the quasi-steady study at SPEEDS into ``out``."""
    return main(["reproduce", "--out", str(out), "--aero", "qs", "--speeds", *SPEEDS,
                 "--quiet", "--no-inputs", *extra])


@pytest.fixture(scope="session")
def qs_reference(tmp_path_factory):
    """Folder of an uninterrupted serial study (``<root>/qs``)."""
    root = tmp_path_factory.mktemp("qs_reference")
    assert reproduce(root) == 0
    return root / "qs"


@pytest.fixture
def qs_copy(qs_reference, tmp_path):
    """A copy of the reference results folder to damage: (root, qs folder)."""
    shutil.copytree(qs_reference, tmp_path / "res" / "qs")
    return tmp_path / "res", tmp_path / "res" / "qs"
