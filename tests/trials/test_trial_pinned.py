"""Seeded whole trials keep their outcomes through speed work (issue 22 item 1): the verdict, the hole, the attempts
and the robot time (the trial's and each attempt's, within 0.1 s) as the code gave them before the per-tick overheads
were removed (recorded from the code of that time, projection vision, the varied world). A change that moves these
numbers changed behaviour, not only speed."""

from __future__ import annotations

import pytest

from wbc.trials.strategy_trial import run_trial

# (strategy, seed, start (x [m], y [m], heading [deg])): success, hole, attempts, sim_time_s, attempt_times_s
PINNED = {
    ("vs-fi", 5, (1.882136, 0.190996, -10.627423)): (True, "target", 2, 42.200, (16.070, 3.836)),
    ("vs", 19, (1.642916, 0.370044, -38.780306)): (True, "target", 1, 23.512, (4.088,)),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(PINNED), ids=lambda c: f"{c[0]}-seed{c[1]}")
def test_a_seeded_trial_gives_its_pinned_outcome(case):
    strategy, seed, start = case
    success, hole, attempts, sim_time, attempt_times = PINNED[case]
    rec = run_trial(strategy, start, seed=seed, vision="project")
    assert (rec["success"], rec["hole"], rec["attempts"]) == (success, hole, attempts), rec["reason"]
    assert rec["sim_time_s"] == pytest.approx(sim_time, abs=0.1)
    assert rec["attempt_times_s"] == pytest.approx(list(attempt_times), abs=0.1)
