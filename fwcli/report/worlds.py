"""The validation worlds' table and plot (``fwcli compare --worlds``): each method's success per
kind of world, pooled over the worlds kept, paired world by world; and with training runs, the
spread of a recipe's success over its training seeds."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from fwcli.evaluate.metrics import mcnemar_p, wilson_interval  # noqa: E402
from fwcli.methods.registry import is_privileged  # noqa: E402
from fwcli.report.tables import fmt_rate, markdown_table  # noqa: E402

ALL = "all kinds"


def _groups(frame: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    kept = frame[frame.accepted.astype(bool)]
    return [*((k, g) for k, g in kept.groupby("kind", sort=False)), (ALL, kept)]


def success(g: pd.DataFrame, method: str) -> tuple[int, int]:
    rows = g[g.method == method]
    return int((rows.outcome == "success").sum()), len(rows)


def paired(g: pd.DataFrame, a: str, b: str) -> tuple[int, int, float]:
    """Worlds only ``a`` flew, worlds only ``b`` flew, and the exact McNemar p of the two."""
    wins = g.assign(win=g.outcome == "success").pivot_table(index=["kind", "world"], columns="method",
                                                             values="win", aggfunc="first")
    return _exact(int((wins[a] & ~wins[b]).sum()), int((~wins[a] & wins[b]).sum()))


def _exact(only_a: int, only_b: int) -> tuple[int, int, float]:
    """The two discordant counts and their exact (binomial) McNemar p."""
    return only_a, only_b, mcnemar_p(only_a, only_b)


def seed_groups(labels: list[str]) -> dict[str, list[str]]:
    """{recipe: its labels}, of the training runs' labels 'RECIPE sSEED' among ``labels``; a
    method named as the recipe (its shipped policy, another seed of it) is among them, first."""
    groups: dict[str, list[str]] = {}
    for label in labels:
        recipe, sep, seed = label.rpartition(" s")
        if sep and seed.isdigit():
            groups.setdefault(recipe, [recipe] if recipe in labels else []).append(label)
    return groups


def recipe_pairs(groups: dict[str, list[str]]) -> dict[tuple[str, str], list[int]]:
    """{(recipe A, recipe B): the training seeds both were flown with}, for every two recipes
    that share a seed: an ablation (one option changed) is read seed against seed."""
    seeds = {tag: {int(label.rpartition(" s")[2]) for label in labels if label != tag}
             for tag, labels in groups.items()}
    tags = list(groups)
    return {(a, b): sorted(seeds[a] & seeds[b])
            for i, a in enumerate(tags) for b in tags[i + 1:] if seeds[a] & seeds[b]}


def paired_over_seeds(g: pd.DataFrame, a: str, b: str, seeds: list[int]) -> tuple[int, int, float]:
    """``paired`` over every (seed, world) pair of recipes ``a`` and ``b``."""
    counts = [paired(g, f"{a} s{seed}", f"{b} s{seed}")[:2] for seed in seeds]
    return _exact(sum(c[0] for c in counts), sum(c[1] for c in counts))


def spread(g: pd.DataFrame, labels: list[str]) -> tuple[float, float, float]:
    """Mean, min and max over seeds of the seeds' success % in ``g``."""
    rates = [100 * k / n for k, n in (success(g, label) for label in labels) if n]
    return (float(np.mean(rates)), min(rates), max(rates)) if rates else (np.nan, np.nan, np.nan)


def worlds_table(frame: pd.DataFrame, methods: list[str], sources: dict[str, str] | None = None,
                 altitudes: str = "uniform", looks: str = "shipped") -> str:
    """Markdown: worlds drawn and kept per kind, each method's success % (Wilson 95 %) over the
    kept ones, McNemar tests of the first method against each other one, and, for training runs
    among them ('RECIPE sSEED'), each recipe's mean and range over its seeds and McNemar tests of
    two recipes seed against seed (``sources``: the weights each flew; ``altitudes``: how the
    open and field worlds drew their height; ``looks``: how their RGB frames looked)."""
    md = ["# Validation worlds, by kind", "",
          "Fresh worlds of the validation partition (never trained on), one episode each: kept when the expert "
          "flies the world's first episode, as the training stream keeps its own; every method flies its second. "
          "Success % with Wilson 95 % intervals over the kept worlds.", ""]
    if altitudes != "uniform":
        md += [f"Open and field worlds drew their height above the ground {altitudes}-uniformly in 20-120 m "
               "(`--world-altitudes`), not uniformly as the training stream does: other worlds than the default "
               "run's.", ""]
    if looks == "drawn":
        md += ["Each world's RGB frame was rendered in a look of its own, drawn from its seed (`--world-looks "
               "drawn`: palette, texture, sun, haze, exposure, sensor noise, blur), not its kind's shipped "
               "palette.", ""]
    if any(is_privileged(m) for m in methods):
        md += ["Rows marked privileged see the whole world, not a camera; the expert is also what keeps a world, "
               "so its figure is an upper reference, not a competitor's.", ""]
    kinds = _groups(frame)
    drawn = frame.drop_duplicates(["kind", "world"])
    md.append(markdown_table(
        ["", *(k for k, _ in kinds)],
        [["worlds drawn / kept", *(f"{len(drawn) if k == ALL else int((drawn.kind == k).sum())} / "
                                   f"{len(g.drop_duplicates(['kind', 'world']))}" for k, g in kinds)],
         *([m + (" (privileged)" if is_privileged(m) else ""),
            *(fmt_rate(*success(g, m)) if success(g, m)[1] else "-" for _, g in kinds)] for m in methods)]))
    first = methods[0]
    if len(methods) > 1:
        tests = []
        for other in methods[1:]:
            for k, g in kinds:
                only_a, only_b, p = paired(g, first, other)
                tests.append([f"{first} vs {other}", k, only_a, only_b, f"{p:.3g}"])
        md += ["", "Paired exact McNemar tests (worlds where only one of the two succeeded):", "",
               markdown_table(["comparison", "kind", f"only {first}", "only other", "p"], tests)]
    groups = seed_groups(methods)
    if groups:
        md += ["", "Over training seeds (each run's policy on the same worlds; a recipe named as a method counts "
               "that method's own policy as one of them): mean success % (min-max).", "",
               markdown_table(["recipe", "seeds", *(k for k, _ in kinds)],
                              [[tag, len(labels), *(_fmt_spread(spread(g, labels)) for _, g in kinds)]
                               for tag, labels in groups.items()])]
    pairs = recipe_pairs(groups)
    if pairs:
        tests = []
        for (a, b), seeds in pairs.items():
            for k, g in kinds:
                for seed in seeds:
                    only_a, only_b, p = paired(g, f"{a} s{seed}", f"{b} s{seed}")
                    tests.append([f"{a} s{seed} vs {b} s{seed}", k, only_a, only_b, f"{p:.3g}"])
                if len(seeds) > 1:
                    only_a, only_b, p = paired_over_seeds(g, a, b, seeds)
                    tests.append([f"{a} vs {b}, {len(seeds)} seeds pooled", k, only_a, only_b, f"{p:.3g}"])
        md += ["", "Recipes against each other, seed by seed (the same worlds; seeds pooled: each (seed, world) "
               "a pair), exact McNemar:", "",
               markdown_table(["comparison", "kind", "only first", "only second", "p"], tests)]
    if sources:
        md += ["", "Training runs flown (the checkpoint `fwcli select` chose, else the final policy):", "",
               *(f"- {label}: {path}" for label, path in sources.items())]
    return "\n".join(md) + "\n"


def _fmt_spread(s: tuple[float, float, float]) -> str:
    return "-" if np.isnan(s[0]) else f"{s[0]:.1f} ({s[1]:.0f}-{s[2]:.0f})"


def write_worlds_report(frame: pd.DataFrame, methods: list[str], out: Path, sources: dict[str, str] | None = None,
                        altitudes: str = "uniform", looks: str = "shipped") -> list[Path]:
    """worlds.md (``worlds_table``) and worlds.png (``plot_worlds``) beside the flown worlds.csv
    and worlds.json in ``out``; returns the four files."""
    (out / "worlds.md").write_text(worlds_table(frame, methods, sources, altitudes, looks))
    return [out / "worlds.md", out / "worlds.csv", out / "worlds.json", plot_worlds(frame, methods, out / "worlds.png")]


def plot_worlds(frame: pd.DataFrame, methods: list[str], out_png: Path) -> Path:
    """Grouped bars: success % per kind (and pooled) for each method, Wilson 95 % whiskers; a
    recipe flown over training seeds is one hatched bar, its seeds' mean, whiskers min to max."""
    kinds = _groups(frame)
    groups = seed_groups(methods)
    seeded = {label for labels in groups.values() for label in labels}
    bars: list[tuple[str, list[str] | None]] = [(m, None) for m in methods if m not in seeded]
    bars += [(f"{tag} ({len(labels)} seed{'s' if len(labels) > 1 else ''})", labels) for tag, labels in groups.items()]
    width = 0.8 / len(bars)
    # Wider than 16 in, a page shows it in pieces. tab20's dark shades first (tab10's colours),
    # then its light ones: past ten bars no two bars share a colour.
    fig, ax = plt.subplots(figsize=(min(2.0 + 0.45 * len(kinds) * len(bars), 16.0), 4.6))
    for i, (m, labels) in enumerate(bars):
        x = np.arange(len(kinds)) + (i - (len(bars) - 1) / 2) * width
        rates, lows, highs = [], [], []
        for _, g in kinds:
            if labels is None:
                k, n = success(g, m)
                rate = 100 * k / n if n else np.nan
                lo, hi = (100 * b for b in wilson_interval(k, n)) if n else (np.nan, np.nan)
            else:
                rate, lo, hi = spread(g, labels)
            rates.append(rate)
            lows.append(rate - lo)
            highs.append(hi - rate)
        ax.bar(x, rates, width, label=m + (" (privileged)" if is_privileged(m) else ""),
               hatch=None if labels is None else "//", color=plt.cm.tab20(2 * i % 20 + 2 * i // 20))
        ax.errorbar(x, rates, yerr=[lows, highs], fmt="none", ecolor="black", capsize=2, lw=0.8)
    ax.set_xticks(np.arange(len(kinds)), [k for k, _ in kinds])
    ax.set_ylim(0, 105)
    ax.set_ylabel("success % (Wilson 95 %; seeds: min-max)" if groups else "success % (Wilson 95 %)")
    ax.set_title("validation worlds, one episode each")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=min(len(bars), 6), frameon=False)
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)
    return out_png
