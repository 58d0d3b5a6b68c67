"""A start far to the side of a moved board: from (1.5, 2.0, -30 deg) in the world drawn from seed 39 the tag is so
small and oblique in the images that the far averaging got about one stereo pose in a hundred frames and had to settle
for what it had; the base now first drives to 2 m in front of the board, from where the averaging gets its readings,
and the trial succeeds. The drive is the approach of a far or oblique board once a stereo reading came, or, since the
first search sees the tag with one camera only here, the glimpse's approach from its one-camera poses."""

from __future__ import annotations

import re

import pytest

from wbc.trials.strategy_trial import run_trial


@pytest.mark.slow
def test_a_far_oblique_start_is_approached_before_the_averaging_and_succeeds():
    rec = run_trial("vs-fi", (1.5, 2.0, -30.0), seed=39)
    texts = [text for _, text in rec["events"]]
    driven = ("approach the far board: in front of the board", "approach the glimpse: facing the glimpsed board")
    k = next(i for i, t in enumerate(texts) if t.startswith(driven))
    if texts[k].startswith(driven[1]):          # the glimpse's approach drove (not only turned) to the board
        assert "driving to 2 m in front of where it will be" in texts[k - 1], texts
    far = next(t for t in texts[k:] if t.startswith("board tag averaged over"))
    assert int(re.search(r"over (\d+) readings", far).group(1)) >= 5 and "only" not in far, texts
    assert not any("going on with them" in t for t in texts), texts
    assert rec["success"] and rec["attempts"] == 1, rec["reason"]
