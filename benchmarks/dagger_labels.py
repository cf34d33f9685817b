"""How learnable the expert's labels are: the label distribution of a DAgger run's aggregate and
the held-out accuracy of a student on subsets of its state.

    python benchmarks/dagger_labels.py runs/train/dagger-memory-s0/aggregate.npz [--epochs 10]

Fits IPO's actor (256-256, tanh) by cross-entropy on 80 % of the labels (a random split) and
scores the rest, on the target features alone, with the latent, and (for a memory or a geometry
run) with the bank and previous action, or the target in turn radii, too; over all held-out states
and over those within 300 m of the target (where the students circled). For a run with soft
targets (``--temperature`` its T, metres), also how far the second-best action's cost is from
the best's: the gap is T ln(p1 / p2).
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from fwcli.learning.dagger import fit
from fwcli.mdp import D_MAX_M, GEOMETRY_DIM, MEMORY_DIM, N_ACTIONS
from fwcli.methods.ipo import ActorCritic


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("aggregate")
    parser.add_argument("--epochs", type=int, default=10)
    parser.add_argument("--latent", type=int, default=256)
    parser.add_argument("--temperature", type=float, default=5.0, help="the run's label temperature, metres")
    args = parser.parse_args()
    torch.set_num_threads(1)
    with np.load(args.aggregate) as saved:
        x, y = saved["states"], saved["labels"]
        targets = saved["targets"] if "targets" in saved else None
    k = args.latent
    extra = x.shape[1] - k - 2
    both = MEMORY_DIM + GEOMETRY_DIM
    memory, geometry = extra in (MEMORY_DIM, both), extra in (GEOMETRY_DIM, both)
    near = x[:, k] * D_MAX_M < 300.0
    share = np.bincount(y, minlength=N_ACTIONS) / len(y)
    print(f"{len(y)} labels; share of each action 0..7: {np.round(100 * share, 1).tolist()} %")
    if targets is not None and args.temperature > 0:
        top = np.sort(targets, axis=1)[:, ::-1]
        gap = args.temperature * np.log(top[:, 0] / np.maximum(top[:, 1], 1e-37))
        pct = np.percentile(gap, [10, 25, 50, 75, 90])
        print(f"cost gap, best to second-best action (m): percentiles 10/25/50/75/90 {np.round(pct, 1).tolist()}; "
              f"tied (< 0.1 m) {100 * np.mean(gap < 0.1):.1f} %")
    train = np.random.default_rng(0).random(len(y)) < 0.8
    subsets = {"target features": list(range(k, k + 2)), "latent + target": list(range(k + 2))}
    m = list(range(k + 2, k + 2 + MEMORY_DIM)) if memory else []
    g = list(range(k + 2 + len(m), x.shape[1])) if geometry else []
    if memory:
        subsets["target + memory"] = list(range(k, k + 2)) + m
        subsets["latent + target + memory"] = list(range(k + 2)) + m
    if geometry:
        subsets["target + geometry"] = list(range(k, k + 2)) + g
        subsets["latent + target + memory + geometry"] = list(range(k + 2)) + m + g
    for name, cols in subsets.items():
        xs = np.ascontiguousarray(x[:, cols])
        torch.manual_seed(0)
        model = ActorCritic(xs.shape[1], N_ACTIONS, 256)
        opt = torch.optim.AdamW(model.pi.parameters(), lr=1e-3, weight_decay=1e-4)
        hard = np.eye(N_ACTIONS, dtype=np.float32)[y[train]]
        _, accuracy = fit(model, opt, xs[train], y[train], hard, args.epochs, 512, torch.Generator().manual_seed(0))
        with torch.no_grad():
            right = model.pi(torch.from_numpy(xs[~train])).argmax(-1).numpy() == y[~train]
        print(f"  {name:<36} train {100 * accuracy:5.1f} %   held out {100 * right.mean():5.1f} %   "
              f"within 300 m {100 * right[near[~train]].mean():5.1f} % ({near[~train].sum()} states)")


if __name__ == "__main__":
    main()
