"""Shared fixtures: the reference data of the original tiso."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

DATA = Path(__file__).parent / "data" / "reference"

#: reference file -> built-in example
REFERENCE_EXAMPLES = {
    "horizSpineExample_2d": "spine2d-single",
    "horizSpineMultiVert_2d": "spine2d-bending",
    "horizSpineExample_3d": "spine3d-single",
    "particle_3d_fourcable": "particle-fourcable",
}


def load_reference(name: str) -> dict:
    """One reference JSON file of the original tiso."""
    return json.loads((DATA / f"{name}.json").read_text())


@pytest.fixture(scope="session")
def core_cases() -> dict:
    """Test vectors for the original's helper functions."""
    return load_reference("core_functions")["cases"]
