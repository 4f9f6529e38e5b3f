"""Simulated t-shirt demonstrations through the perception extractor, against fluents.dat
(a small sample; examples/simulated_vs_real_fluents.py runs 50)."""

import numpy as np
import pytest

from deductive_fold.world.consistency import (
    format_range_table,
    range_comparison,
    ranking_agreement,
    simulate_table,
)


@pytest.fixture(scope="module")
def simulated():
    return simulate_table(5, "t-shirt", seed=7)


def test_simulated_states_are_measured_one_row_per_state(simulated):
    sim, demos = simulated
    assert sim.video_ids() == [1, 2, 3, 4, 5]
    assert len(sim) == sum(len(d.states) for d in demos)
    assert sim.fluent_names[:3] == ["thickness", "width", "height"]


def test_simulated_fluents_fall_in_the_real_ranges(simulated, table):
    sim, _ = simulated
    rows = {r["fluent"]: r for r in range_comparison(table, sim)}
    # sizes and thickness of the initial and final states: inside the real ranges, the
    # sizes to within a pixel of the camera's mask (5 mm; a 5-shirt sample's narrowest
    # is 0.3 mm under the data's narrowest)
    for name, tags, slack in (("thickness", ("initial", "final"), 0.0),
                              ("width", ("initial", "final"), 0.005),
                              ("height", ("initial",), 0.005)):
        for tag in tags:
            (lo, hi), (s_lo, s_hi) = rows[name][tag]["real"], rows[name][tag]["simulated"]
            assert lo - slack <= s_lo and s_hi <= hi + slack, (name, tag, rows[name][tag])
    # every fluent: the simulated median inside the real range, most values too
    for name, r in rows.items():
        for tag in ("initial", "final"):
            lo, hi = r[tag]["real"]
            assert lo <= r[tag]["simulated_median"] <= hi, (name, tag, r[tag])
            assert r[tag]["inside"] >= 0.6, (name, tag, r[tag])
    text = format_range_table(list(rows.values()))
    assert len(text.splitlines()) == 2 + 12 and "hu7" in text


def test_the_real_utility_prefers_the_simulated_final_states(simulated, models):
    sim, _ = simulated
    model = models[0]
    res = ranking_agreement(model, sim)
    assert res["n"] == 5 and res["agreement"] == 1.0
    assert np.min(res["gains"]) > 0
