"""fwcli report --results: a page's marked tables rebuilt from run directories, checked against
Wilson's closed form and the exact binomial McNemar test computed here by hand."""

import json
import math

import pandas as pd

PAGE = """# Results

Prose the rebuild must keep.

<!-- results: wind -->
| stale | table |
<!-- /results: wind -->

More prose.

<!-- results: worlds -->
<!-- /results: worlds -->
"""

SPEC = """
[[table]]
name = "wind"
columns = ["city", "valley"]
versus = "base"

[[table.row]]
key = "base"
label = "**the default**"
run = "base/{column}"

[[table.row]]
label = "a challenger"
run = {city = "other/city"}

[[table]]
name = "worlds"
columns = ["clutter", "all kinds"]

[[table.row]]
label = "planner"
worlds = "cmp"
method = "mpp"
"""


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    p = k / n
    centre, half = p + z * z / (2 * n), z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (centre - half) / (1 + z * z / n), (centre + half) / (1 + z * z / n)


def exact_mcnemar(a: int, b: int) -> float:
    n = a + b
    return min(1.0, 2 * sum(math.comb(n, i) for i in range(min(a, b) + 1)) / 2 ** n)


def write_run(path, wins: list[bool]) -> None:
    path.mkdir(parents=True)
    pd.DataFrame({"episode": range(len(wins)), "outcome": ["success" if w else "collision" for w in wins],
                  "path": "p"}).to_csv(path / "episodes.csv", index=False)
    (path / "manifest.json").write_text(json.dumps({"scene": {"name": path.name}, "config": {"episodes": len(wins)}}))


def test_tables_rebuilt_from_runs(tmp_path, cli):
    runs = tmp_path / "runs"
    base_city = [True] * 18 + [False] * 2            # 18 / 20
    other_city = [False] * 7 + [True] * 13           # 13 / 20: only base flies 0-6 less 18,19
    write_run(runs / "base/city", base_city)
    write_run(runs / "base/valley", [True] * 20)
    write_run(runs / "other/city", other_city)
    worlds = pd.DataFrame({"kind": ["clutter"] * 4 + ["terrain"] * 2, "world": [0, 1, 2, 3, 0, 1],
                           "accepted": [True, True, True, False, True, True], "method": "mpp",
                           "outcome": ["success", "collision", "success", "success", "success", "success"]})
    (runs / "cmp").mkdir()
    worlds.to_csv(runs / "cmp/worlds.csv", index=False)
    page = tmp_path / "results.md"
    page.write_text(PAGE)
    (tmp_path / "results.toml").write_text(SPEC)

    result = cli("report", "--results", str(page), "--runs-root", str(runs))
    assert result.code == 0, result.err
    text = page.read_text()
    assert text.startswith("# Results\n\nProse the rebuild must keep.\n") and "\nMore prose.\n" in text

    lo, hi = wilson(18, 20)
    only_base = sum(a and not b for a, b in zip(base_city, other_city, strict=True))
    only_other = sum(b and not a for a, b in zip(base_city, other_city, strict=True))
    assert (only_base, only_other) == (7, 2)
    lo2, hi2 = wilson(13, 20)
    assert f"| **the default** | 90.0 [{100 * lo:.1f}, {100 * hi:.1f}] | 100.0 [" in text
    assert (f"| a challenger | 65.0 [{100 * lo2:.1f}, {100 * hi2:.1f}] (2 / 7, p = {exact_mcnemar(2, 7):.2g}) | - |"
            in text)
    lo3, hi3 = wilson(2, 3)   # the rejected world is not counted
    assert f"| planner | 66.7 [{100 * lo3:.1f}, {100 * hi3:.1f}] | 80.0 [" in text
    assert "stale" not in text

    # A second rebuild changes nothing; a missing run is one line, exit 2, the page untouched.
    cli("report", "--results", str(page), "--runs-root", str(runs))
    assert page.read_text() == text
    result = cli("report", "--results", str(page), "--runs-root", str(tmp_path / "elsewhere"))
    assert result.code == 2 and "not found" in result.err
    assert page.read_text() == text
    # A run still flying (fewer episodes than it asked for) is no table's cell yet.
    manifest = runs / "other/city/manifest.json"
    manifest.write_text(json.dumps({"scene": {"name": "city"}, "config": {"episodes": 40}}))
    result = cli("report", "--results", str(page), "--runs-root", str(runs))
    assert result.code == 2 and "20 of its 40 episodes so far" in result.err and page.read_text() == text


def test_bad_spec_refused(tmp_path, cli):
    page = tmp_path / "results.md"
    page.write_text(PAGE)
    (tmp_path / "results.toml").write_text('[[table]]\nname = "wind"\ncolumns = ["city"]\nversus = "nobody"\n'
                                          '[[table.row]]\nlabel = "x"\nrun = "x/{column}"\n')
    result = cli("report", "--results", str(page))
    assert result.code == 2 and "versus = 'nobody'" in result.err
    assert page.read_text() == PAGE


def test_the_results_page_has_a_block_for_every_table_of_its_spec():
    """docs/results.md and docs/results.toml agree, so that the rebuild finds every table (the
    runs themselves are the user's: made by the commands beside each table)."""
    from pathlib import Path

    from fwcli.report.results import _block, read_spec

    docs = Path(__file__).resolve().parents[1] / "docs"
    text = (docs / "results.md").read_text()
    for table in read_spec(docs / "results.toml"):
        assert len(_block(table.name).findall(text)) == 1, table.name
