"""Shared fixtures: the shipped dataset and its analysis (computed once per session)."""

from __future__ import annotations

import pytest

from hf_analysis.analysis import run_analysis
from hf_analysis.dataset import load_csv


@pytest.fixture(scope="session")
def shipped():
    """The validated shipped synthetic dataset."""
    return load_csv()


@pytest.fixture(scope="session")
def analysis(shipped):
    """The full analysis of the shipped dataset (no files written)."""
    return run_analysis(shipped)
