"""The loop's behaviour, pinned (`golden.py`): each of a dozen fixed episodes does exactly what
it did before the loop's redesign: the same steps with the same timesteps, verdicts,
recoveries and failure reasons. A change that alters behaviour on purpose writes
`golden.json` again in the same commit and says why."""

from __future__ import annotations

import json

import pytest
from golden import CASES, GOLDEN, record

pytestmark = pytest.mark.sim

EXPECTED = json.loads(GOLDEN.read_text())


def test_every_case_has_its_record():
    assert sorted(EXPECTED) == sorted(CASES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_episode_does_what_it_did(name):
    got, want = record(name), EXPECTED[name]
    # the parts one by one first, so that a failure names what changed
    for key in ("failure", "recoveries", "verdicts", "order", "steps"):
        assert got[key] == want[key], key
    assert got == want
