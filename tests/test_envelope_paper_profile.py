"""The paper profile (every envelope limit off) reproduces the pre-envelope results bit for bit.

The reference is known data: what Hybrid-A* returned on every bundled scenario at commit
abea762, the last commit before the envelope, recorded by
``tests/benchmarks/paper_profile_reference.py`` (travel times as ``repr`` and a SHA-256 of
the whole re-simulated path array).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE / "benchmarks"))
from paper_profile_reference import run_case  # noqa: E402

REFERENCE = json.loads((HERE / "data" / "paper_profile_reference.json").read_text())["cases"]


@pytest.mark.paper
@pytest.mark.parametrize("key", sorted(REFERENCE))
def test_paper_profile_reproduces_the_pre_envelope_planner(key):
    name, variant = key.split("/")
    assert run_case(name, variant) == REFERENCE[key]
