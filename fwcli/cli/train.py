"""``fwcli train``: train IPO, PPO, a baseline or the DAgger student on the training worlds.

Its options are the fields of ``TrainRequest`` (their help, bounds and checks live there); this
module parses them, hands the request on and shows the progress."""

from __future__ import annotations

import inspect
from typing import Annotated, get_type_hints

import typer
from rich.markup import escape

from fwcli.cli.common import on_interrupt, out_console, progress, shipped_line
from fwcli.learning.request import TrainRequest
from fwcli.methods.registry import entry, trainable_methods


def train(**options) -> None:
    """Train a policy on worlds of other seeds than the shipped and validation ones.

    Writes log.csv (every update), a checkpoint to resume from, policy snapshots every 500
    episodes (for fwcli select), the final weights and reward_curve.png."""
    from fwcli.config import claim_output_dir
    from fwcli.learning.runs import SNAPSHOT_EVERY_EPISODES, check_recipe
    from fwcli.learning.train import train_method
    from fwcli.perception.weights import read_manifest
    from fwcli.provenance import command
    from fwcli.report.training_plot import plot_reward_curves

    request = TrainRequest(**options).validated()
    run, tag = request.run_dir, request.tag
    claim_output_dir(run, "training run directory")
    check_recipe(run, request.recipe())
    on_interrupt(lambda: f"the last checkpoint is kept in {run}; the same command carries on from it: {command()}")
    with progress() as bar:
        task = bar.add_task(f"training {tag}", total=request.episodes)
        drawn = {"mark": None}  # the snapshot mark the curve was last drawn at (None: not yet seen)

        def on_update(row: dict) -> None:
            bar.update(task, completed=min(row["episodes"], request.episodes), description=(
                f"training {tag} (success {row['success_rate']:.0%}, return {row['mean_return']:.1f}"
                + (f", entropy w {row['entropy_weight']:.3f}" if "entropy_weight" in row else "")
                + (f", agrees with the {'teacher' if request.teacher else 'expert'} {row['agreement']:.0%}"
                   if "agreement" in row else "") + ")"))
            # The curve redrawn at every snapshot mark: a run of many sessions can be looked at as it trains.
            mark = int(row["episodes"]) // SNAPSHOT_EVERY_EPISODES
            if drawn["mark"] is not None and mark > drawn["mark"]:
                plot_reward_curves({tag: run / "log.csv"}, run / "reward_curve.png", f"{tag}: training")
            drawn["mark"] = mark

        final = train_method(request, on_update)
    png = plot_reward_curves({tag: run / "log.csv"}, run / "reward_curve.png", f"{tag}: training")
    trained = read_manifest(final.with_suffix(""))
    out_console.print(f"trained {trained['episodes']} episodes ({trained['steps']} env steps; asked for "
                      f"{request.episodes}: the last update ends with the episode that reaches the budget)")
    out_console.print(f"wrote {final}, {run / 'log.csv'}, {png}")
    if request.ship:
        from fwcli.methods.policy import ship_policy

        out_console.print(shipped_line(ship_policy(final.with_suffix(""), request.ship_name, png, request.ship_to),
                                       request.ship_name))


def _options() -> list[inspect.Parameter]:
    """``TrainRequest``'s fields as typer options; the method's help lists the trainable methods."""
    types = get_type_hints(TrainRequest)
    params = []
    for f in TrainRequest.options():
        meta = dict(f.metadata)
        text = meta.pop("help")
        if f.name == "method":
            text = "; ".join(f"{m}: {entry(m).help}" for m in trainable_methods()) + "."
        annotation = Annotated[types[f.name], typer.Option(help=escape(text), **meta)]
        params.append(inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=f.default,
                                        annotation=annotation))
    return params


train.__signature__ = inspect.Signature(_options())
train.__annotations__ = {p.name: p.annotation for p in train.__signature__.parameters.values()}
