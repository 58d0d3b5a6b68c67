"""A start far to the side of a moved board: from (1.5, 2.0, -30 deg) in the world drawn from seed 39 the tag is so
small and oblique in the images that the far averaging got about one stereo pose in a hundred frames and had to settle
for what it had; the base now first drives to 2 m in front of the board (the approach of a far or oblique board), from
where the averaging gets its readings, and the trial succeeds."""

from __future__ import annotations

import re

import pytest

from wbc.trials.strategy_trial import run_trial


@pytest.mark.slow
def test_a_far_oblique_start_is_approached_before_the_averaging_and_succeeds():
    rec = run_trial("vs-fi", (1.5, 2.0, -30.0), seed=39)
    texts = [text for _, text in rec["events"]]
    k = next(i for i, t in enumerate(texts) if t.startswith("approach the far board: in front of the board"))
    far = next(t for t in texts[k:] if t.startswith("board tag averaged over"))
    assert int(re.search(r"over (\d+) readings", far).group(1)) >= 5 and "only" not in far, texts
    assert not any("going on with them" in t for t in texts), texts
    assert rec["success"] and rec["attempts"] == 1, rec["reason"]
