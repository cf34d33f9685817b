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
from fwcli.world.stream import STREAM_KINDS


def test_world_seeds_are_validation_seeds_distinct_across_kinds():
    seeds = [world_seed(k, n) for k in ("city", "line-cruising", "valley", "open", "field") for n in range(100)]
    assert len(set(seeds)) == 500 and all(partition(s) == "validation" for s in seeds)
    assert world_seed("city", 0) == VALIDATION_RANGE[0]
    with pytest.raises(ValueError):
        world_seed("city", 100)
    # fwcli select's pool: 25 of each of the eight kinds, validation seeds none of the compared use.
    compared = {world_seed(k, n) for k in STREAM_KINDS for n in range(100)}
    chosen_on = [world_seed(k, n, "select") for k in STREAM_KINDS for n in range(25)]
    assert len(set(chosen_on)) == 200 and all(partition(s) == "validation" for s in chosen_on)
    assert not compared & set(chosen_on)
    with pytest.raises(ValueError):
        world_seed("open", 25, "select")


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


def test_the_spread_over_training_seeds_is_each_seeds_rate_and_their_mean():
    rows = []
    # 4 city worlds kept: 'R s0' flies 3 of them, 'R s1' 1; 'A' (a method) all 4.
    for w in range(4):
        rows += [("city", w, True, "A", "success"), ("city", w, True, "R s0", "success" if w < 3 else "collision"),
                 ("city", w, True, "R s1", "success" if w == 0 else "timeout")]
    text = worlds_table(frame(rows), ["A", "R s0", "R s1"],
                        {"R s0": "/runs/R-s0/selected", "R s1": "/runs/R-s1/policy"})
    # Seeds at 75 % and 25 %: mean 50, range 25-75, per kind and pooled.
    assert "| recipe | seeds | city | all kinds |" in text
    assert "| R | 2 | 50.0 (25-75) | 50.0 (25-75) |" in text
    assert "- R s0: /runs/R-s0/selected" in text and "| A vs R s1 | city | 3 | 0 | 0.25 |" in text
    # A method is not a seed: 'A' has no row in the spread table.
    assert "| A | 1 |" not in text
    # A method named as the recipe is one of its seeds (the shipped policy is a training run's).
    rows += [("city", w, True, "R", "success" if w < 2 else "collision") for w in range(4)]
    text = worlds_table(frame(rows), ["A", "R", "R s0", "R s1"])
    assert "| R | 3 | 50.0 (25-75) | 50.0 (25-75) |" in text  # 50, 75, 25


def test_two_recipes_are_tested_seed_against_seed_and_pooled():
    """An ablation ('R' with an option, 'Q' without) reads seed s0 against s0, s1 against s1,
    and every (seed, world) pair pooled."""
    outcomes = {  # 4 city worlds
        "R s0": "SSSC", "Q s0": "SCCC",   # only R: worlds 1, 2; only Q: none -> 2 / 0, p = 0.5
        "R s1": "SCSS", "Q s1": "SSCS",   # only R: world 2; only Q: world 1 -> 1 / 1, p = 1
        "R s2": "SSSS",                    # Q has no seed 2: not paired
    }
    rows = [("city", w, True, m, "success" if o[w] == "S" else "collision") for m, o in outcomes.items()
            for w in range(4)]
    text = worlds_table(frame(rows), list(outcomes))
    assert "| R s0 vs Q s0 | city | 2 | 0 | 0.5 |" in text
    assert "| R s1 vs Q s1 | city | 1 | 1 | 1 |" in text
    # Pooled: 3 / 1; two-sided exact binomial p of 3 in 4 = 0.625. No 's2' pair.
    assert "| R vs Q, 2 seeds pooled | city | 3 | 1 | 0.625 |" in text
    assert "s2 vs" not in text


def training_folder(root, runs: dict[str, bool]) -> None:
    """Training runs named as fwcli train names them, each a copy of the shipped IPO policy;
    ``runs``: {run name: whether `fwcli select` chose a checkpoint}. One unfinished run besides."""
    import shutil

    from fwcli.models import find_policy

    for name, selected in runs.items():
        run = root / name
        run.mkdir(parents=True)
        (run / "log.csv").write_text("episodes,steps,successes,batch_episodes,success_rate,mean_return,wall_s\n"
                                     "20,900,5,20,0.25,10.0,12.0\n40,1800,10,20,0.5,20.0,24.0\n")
        for stem in ("policy", *(["selected"] if selected else [])):
            shutil.copy(find_policy("ipo").with_name("ipo.pt"), run / f"{stem}.pt")
            shutil.copy(find_policy("ipo").with_name("ipo.json"), run / f"{stem}.json")
    (root / "ipo-late-s9").mkdir()
    (root / "ipo-late-s9" / "log.csv").write_text("episodes\n")  # still training: no policy.json


def test_training_runs_fly_as_tag_and_seed_with_the_checkpoint_chosen(tmp_path):
    from fwcli.learning.validation_worlds import Flier, training_fliers

    training_folder(tmp_path, {"ipo-stream-s1": True, "ipo-stream-s0": False, "ppo-stream-s0": False,
                               "ipo-s0": False})
    # ipo-s0 holds the shipped IPO's own weights: its rows are the method's, it does not fly twice.
    fliers = training_fliers(tmp_path, ["ipo", "mpp"])
    assert fliers == [Flier("ipo-stream s0", "ipo", str((tmp_path / "ipo-stream-s0" / "policy").resolve())),
                      Flier("ipo-stream s1", "ipo", str((tmp_path / "ipo-stream-s1" / "selected").resolve()))]
    # The shipped weights under a run's label fly what the method flies by name, world by world.
    got = fly_worlds(["open"], 1, ["ipo", fliers[1]], 0, tmp_path / "w.csv")
    assert list(got.method) == ["ipo", "ipo-stream s1"]
    assert got.outcome.iloc[0] == got.outcome.iloc[1] and got.path_length_m.iloc[0] == got.path_length_m.iloc[1]


def test_compare_flies_training_runs_on_the_worlds_and_reports_their_spread(cli, tmp_path):
    training_folder(tmp_path / "train", {"ipo-stream-s0": False, "ipo-stream-s1": False})
    out = tmp_path / "c"
    r = cli("compare", "--scenes", "", "--methods", "ipo", "--worlds", "1", "--world-kinds", "open",
            "--training", str(tmp_path / "train"), "--out", str(out))
    assert r.code == 0, r.err
    rows = pd.read_csv(out / "worlds.csv")
    assert sorted(rows.method) == ["ipo", "ipo-stream s0", "ipo-stream s1"]
    assert rows.outcome.nunique() == 1  # three copies of one policy, one world
    k = int((rows.outcome == "success").iloc[0])
    text = (out / "worlds.md").read_text()
    assert f"| ipo-stream | 2 | {100.0 * k:.1f} ({100 * k}-{100 * k}) |" in text
    assert (out / "worlds.png").is_file() and (out / "training.md").is_file()
    empty = tmp_path / "none"
    empty.mkdir()
    r = cli("compare", "--scenes", "", "--methods", "mpp", "--worlds", "1", "--training", str(empty),
            "--out", str(tmp_path / "d"))
    assert r.code == 2 and "no finished run" in r.err and len(r.err.strip().splitlines()) == 1
    assert not (tmp_path / "d").exists()


def test_log_heights_fly_other_worlds_and_rows_keep_their_settings(tmp_path, cli):
    from fwcli.world.stream import ALTITUDE_AGL_M, stream_world

    seed = world_seed("open", 0)
    uniform, log = stream_world("open", seed).params, stream_world("open", seed, "log").params
    # One draw u either way: lo + (hi - lo) u against lo (hi / lo)^u, the same u.
    lo, hi = ALTITUDE_AGL_M
    u = (uniform["altitude_agl_m"] - lo) / (hi - lo)
    assert log["altitude_agl_m"] == pytest.approx(lo * (hi / lo) ** u, abs=0.1)
    assert {k: v for k, v in log.items() if k != "altitude_agl_m"} == {
        k: v for k, v in uniform.items() if k != "altitude_agl_m"}
    out = tmp_path / "worlds.csv"  # where fwcli compare --out tmp_path keeps them
    rows = fly_worlds(["open"], 1, ["direct"], 0, out, altitudes="log")
    assert rows.accepted.all() and (rows.outcome == "success").all()
    # Rows flown with log heights are not resumed as uniform ones, nor with another seed.
    with pytest.raises(ValueError, match="altitudes log"):
        fly_worlds(["open"], 1, ["direct"], 0, out)
    r = cli("compare", "--scenes", "", "--methods", "direct", "--worlds", "1", "--world-kinds", "open",
            "--seed", "3", "--world-altitudes", "log", "--out", str(tmp_path))
    assert r.code == 2 and "seed 0 (asked: 3)" in r.err and len(r.err.strip().splitlines()) == 1
    r = cli("compare", "--scenes", "", "--methods", "direct", "--worlds", "1", "--world-altitudes", "high",
            "--out", str(tmp_path / "x"))
    assert r.code == 2 and "--world-altitudes must be one of" in r.err


def test_drawn_world_looks_render_each_world_in_its_own_look_and_rows_keep_the_setting(tmp_path, cli, monkeypatch):
    """--world-looks drawn: a mono source's simulation of world n renders in the look of that
    world's seed (Appearance.for_world); its rows are not resumed as shipped-look ones; and the
    option is refused where no RGB frame is read."""
    import fwcli.simulation

    looks = []
    real = fwcli.simulation.Simulation

    def recording(*args, **kwargs):
        looks.append(kwargs.get("look"))
        return real(*args, **kwargs)

    monkeypatch.setattr(fwcli.simulation, "Simulation", recording)
    out = tmp_path / "worlds.csv"
    rows = fly_worlds(["open"], 1, ["direct"], 0, out, depth_source="mono-drawn", looks="drawn")
    assert rows.accepted.all() and looks == [world_seed("open", 0)]
    with pytest.raises(ValueError, match="looks drawn"):
        fly_worlds(["open"], 1, ["direct"], 0, out, depth_source="mono-drawn")
    r = cli("compare", "--scenes", "", "--methods", "direct", "--worlds", "1", "--world-looks", "drawn",
            "--out", str(tmp_path / "x"))
    assert r.code == 2 and "only --depth-source mono or mono-drawn" in r.err and not (tmp_path / "x").exists()
