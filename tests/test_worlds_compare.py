"""``fwcli compare --worlds``: validation worlds pooled by kind, paired world by world, resumed,
the same for any number of workers; and its table against hand counts."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fwcli.evaluate.metrics import wilson_interval
from fwcli.learning.validation_worlds import COLUMNS, fly_worlds, world_seed
from fwcli.learning.worlds import VALIDATION_RANGE, partition
from fwcli.report.worlds import paired, worlds_table


def test_world_seeds_are_validation_seeds_distinct_across_kinds():
    seeds = [world_seed(k, n) for k in ("city", "line-cruising", "valley", "open", "field") for n in range(100)]
    assert len(set(seeds)) == 500 and all(partition(s) == "validation" for s in seeds)
    assert world_seed("city", 0) == VALIDATION_RANGE[0]
    with pytest.raises(ValueError):
        world_seed("city", 100)


def frame(rows: list[tuple]) -> pd.DataFrame:
    """(kind, world, accepted, method, outcome) rows as fly_worlds writes them."""
    return pd.DataFrame([{"kind": k, "world": w, "accepted": a, "method": m, "outcome": o} for k, w, a, m, o in rows])


def test_the_table_pairs_worlds_and_counts_only_the_kept_ones():
    rows = []
    # city: 5 worlds kept, A flies 4 (0-3), B flies 2 (3, 4); world 5 rejected (outcomes blank).
    for w in range(5):
        rows += [("city", w, True, "A", "success" if w < 4 else "collision"),
                 ("city", w, True, "B", "success" if w >= 3 else "timeout")]
    rows += [("city", 5, False, "A", np.nan), ("city", 5, False, "B", np.nan)]
    # open: 2 kept, both fly both.
    rows += [("open", w, True, m, "success") for w in range(2) for m in "AB"]
    f = frame(rows)
    # Only A: worlds 0-2 (3); only B: world 4 (1); exact two-sided binomial p of 3 in 4 = 0.625.
    assert paired(f[f.accepted & (f.kind == "city")], "A", "B") == (3, 1, 0.625)
    text = worlds_table(f, ["A", "B"])
    lo, hi = wilson_interval(4, 5)
    assert "| worlds drawn / kept | 6 / 5 | 2 / 2 | 8 / 7 |" in text
    assert f"| A | 80.0 [{100 * lo:.1f}, {100 * hi:.1f}] | 100.0" in text
    lo, hi = wilson_interval(4, 7)
    assert "| B | 40.0 " in text and f"57.1 [{100 * lo:.1f}, {100 * hi:.1f}] |" in text
    assert "| A vs B | city | 3 | 1 | 0.625 |" in text and "| A vs B | all kinds | 3 | 1 | 0.625 |" in text


def test_worlds_resume_add_a_method_and_do_not_depend_on_workers(tmp_path):
    one, two = tmp_path / "one.csv", tmp_path / "two.csv"
    a = fly_worlds(["open"], 2, ["direct"], 0, one, workers=1)
    b = fly_worlds(["open"], 2, ["direct"], 0, two, workers=2)
    pd.testing.assert_frame_equal(a, b)
    assert list(a.columns) == COLUMNS and list(a.world) == [0, 1] and a.accepted.all()
    # Open worlds hold ground alone: flying straight at the target reaches it.
    assert (a.outcome == "success").all()
    # A second method flies only what is missing: the first method's rows are kept as they were.
    c = fly_worlds(["open"], 2, ["direct", "expert"], 0, one, workers=1)
    assert len(pd.read_csv(one)) == 4 and list(c.method) == ["direct", "expert"] * 2
    pd.testing.assert_frame_equal(c[c.method == "direct"].reset_index(drop=True), a)


def test_bad_worlds_options_are_one_line_errors(cli, tmp_path):
    for args, says in ((("--worlds", "101"), "101"),
                       (("--worlds", "2", "--world-kinds", "moon"), "unknown stream kind"),
                       (("--worlds", "2", "--backend", "ray"), "--worlds flies in local worker processes"),
                       (("--scenes", ""), "--scenes too unless --worlds")):
        r = cli("compare", "--methods", "direct", *args, "--out", str(tmp_path / "c"))
        assert r.code == 2, (args, r.err)
        assert says in r.err, r.err
    assert not (tmp_path / "c").exists()
