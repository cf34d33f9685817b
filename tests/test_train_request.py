"""The training request: one place for every option of ``fwcli train`` and its checks, and a
trainable method added as one class and one ``register`` line."""

from __future__ import annotations

import json

import pytest

from fwcli.errors import UserError
from fwcli.learning.request import TrainRequest


def toy_trainer(training):
    """Flies its envs with the straight-ahead action, one log row an episode; its 'policy' is one
    number, the share of episodes that reached the target."""
    import torch

    from fwcli.learning.runs import TrainingRun

    r = training.request
    run = TrainingRun(training.out, ["episodes", "steps", "successes", "success_rate", "mean_return"], "ckpt.pt")
    env = training.env_fns()[0]()
    episodes = steps = successes = 0
    while episodes < r.episodes:
        env.reset(seed=r.seed + episodes)
        done, total = False, 0.0
        while not done:
            _, reward, terminated, truncated, info = env.step(0)
            steps, total, done = steps + 1, total + reward, terminated or truncated
        episodes += 1
        successes += info["outcome"] == "success"
        row = {"episodes": episodes, "steps": steps, "successes": successes, "success_rate": successes / episodes,
               "mean_return": total}
        run.log(row)
        training.on_update(row)
    env.close()
    share = torch.nn.Linear(1, 1)
    torch.nn.init.constant_(share.weight, successes / episodes)
    return run.finish(share, {**training.manifest, "episodes": episodes, "steps": steps, "config": {}})


def test_a_trainer_registered_in_one_line_trains_through_the_cli(cli, tmp_path):
    import pandas as pd

    from fwcli.methods.registry import register, unregister

    register("toy", lambda options, camera: None, "a toy", kind="learned", trainer=toy_trainer)
    try:
        run = tmp_path / "toy"
        r = cli("train", "--method", "toy", "--worlds", "fixed", "--episodes", "2", "--envs", "1", "--out", str(run))
        assert r.code == 0, r.err
        assert "trained 2 episodes" in r.out
        log = pd.read_csv(run / "log.csv")
        manifest = json.loads((run / "policy.json").read_text())
        assert list(log.episodes) == [1, 2] and manifest["steps"] == log.steps.iloc[-1] > 10
        # It was handed the run's worlds and encoder, as every trainer is.
        assert manifest["worlds"] == "fixed" and manifest["encoder"]["name"] == "encoder"
        assert json.loads((run / "recipe.json").read_text())["method"] == "toy"
        r = cli("train", "--method", "toy", "--worlds", "fixed", "--episodes", "2", "--envs", "1", "--seed", "1",
                "--out", str(run))
        assert r.code == 2 and "was started with --seed 0" in r.err  # its recipe kept, as any run's
    finally:
        unregister("toy")
    register("flies-only", lambda options, camera: None, "not trainable", kind="planner")
    try:
        r = cli("train", "--method", "flies-only", "--out", str(tmp_path / "x"))
        assert r.code == 2 and "unknown method 'flies-only'" in r.err
    finally:
        unregister("flies-only")


def test_the_request_checks_each_option_once_in_one_line():
    for request, message in (
        (TrainRequest(method="ppo", memory=True), "apply to --method dagger only"),
        (TrainRequest(method="dagger", entropy=0.01), "--entropy applies to --method ipo or ppo only"),
        (TrainRequest(worlds="fixed", wind_mps=5.0), "stay as built"),
        (TrainRequest(worlds="stream", near_kinds="open"), "give --near-starts too"),
        (TrainRequest(method="dagger", label_aim_ties=1.0), "give --label-aim too"),
        (TrainRequest(method="dqn", rollouts="workers"), "collects ipo's and ppo's batches"),
        (TrainRequest(turbulence="gale"), "--turbulence must be one of"),
        (TrainRequest(worlds="stream-wide", without_kinds="canyons"), "not among the kinds"),
        (TrainRequest(depth_source="sonar"), "unknown depth source 'sonar'"),
        (TrainRequest(depth_source="mono", depth_noise=True), "give one of the two"),
        (TrainRequest(looks="drawn"), "only --depth-source mono or mono-drawn reads"),
        (TrainRequest(worlds="fixed", depth_source="mono", looks="drawn"), "on a stream"),
        (TrainRequest(depth_source="mono", looks="painted"), "--looks must be one of"),
    ):
        with pytest.raises(UserError, match=message):
            request.validated()


def test_a_distilled_student_reads_its_teachers_state():
    taught = TrainRequest(method="dagger", teacher="dagger-aim6").validated()
    assert (taught.memory, taught.geometry, taught.course_view) == (True, True, True)  # the default's state
    assert taught.tag == "dagger-memory-geometry-cv-distill"
    with pytest.raises(UserError, match="--wind-state: the --teacher dagger-aim6 reads a state without it"):
        TrainRequest(method="dagger", teacher="dagger-aim6", wind_state=True).validated()


def test_kind_teachers_are_checked_before_any_work():
    """A specialist teaches a trained kind of a stream, beside a --teacher, and reads its state."""
    ok = TrainRequest(method="dagger", teacher="dagger-aim6", worlds="stream-wide", kind_teachers="clutter=dagger-int8")
    assert ok.validated().recipe()["kind_teachers"] == {"clutter": "dagger-int8"}  # calm: the course view is moot
    taught = {"method": "dagger", "teacher": "dagger-aim6", "worlds": "stream-wide"}
    for request, message in (
        (TrainRequest(method="dagger", worlds="stream-wide", kind_teachers="clutter=dagger-int8"), "give --teacher"),
        (TrainRequest(**taught, kind_teachers="canyons=dagger-int8"), "canyons: give KIND=POLICY"),
        (TrainRequest(**taught, wind_mps=5, kind_teachers="clutter=dagger-int8"), "reads another state or encoder"),
        (TrainRequest(method="dagger", teacher="dagger-aim6", worlds="stream-wide", kind_teachers="clutter=ipo"),
         "reads another state or encoder"),
    ):
        with pytest.raises(UserError, match=message):
            request.validated()


def test_the_recipe_is_what_runs_before_the_request_kept():
    """A run started before the request resumes: the default's recipe, key for key, as recipe.json
    files of earlier runs hold it (options added later are written only when set)."""
    assert TrainRequest(method="dagger", seed=3).recipe() == {
        "method": "dagger", "seed": 3, "envs": 2, "worlds": "stream", "episodes_per_world": 4, "entropy": None,
        "distance_only": False, "memory": False, "geometry": False, "label_temperature": None, "label_aim": None,
        "label_aim_cap": None, "label_aim_ties": None, "int8_consistency": None, "teacher": None, "init": None,
        "critic_warmup": 5, "imitation": "none", "imitation_weight": 0.1, "wind_mps": 0.0, "turbulence": "none",
        "altitudes": "uniform", "near_starts": 0.0, "near_kinds": None, "encoder": None, "without_kinds": None,
        "rollouts": None}
    windy = TrainRequest(method="dagger", gust_mps=5.0, course_view=True, depth_noise=True).recipe()
    assert (windy["gust_mps"], windy["course_view"], windy["depth_noise"]) == (5.0, True, True)
    assert TrainRequest(without_kinds="city, valley,city").held_out == ("city", "valley")


def test_kind_weights_draw_a_kind_that_many_times_a_turn():
    from fwcli.learning.trainer import make_env
    from fwcli.learning.worlds import stream_kinds

    assert stream_kinds("stream", weights={"valley": 3}) == ("city", "line-cruising", "valley", "valley", "valley",
                                                             "open", "field")
    request = TrainRequest(method="dagger", worlds="stream", kind_weights="valley=3, open=2").validated()
    assert request.weights == {"valley": 3, "open": 2} and request.recipe()["kind_weights"] == {"valley": 3, "open": 2}
    assert "kind_weights" not in TrainRequest(method="dagger").recipe()  # runs before it resume as they were
    env = make_env("stream", 0, 0, kind_weights=request.weights)()  # a training env process's stream
    assert env.worlds.kinds.count("valley") == 3 and env.worlds.kinds.count("open") == 2 and len(env.worlds.kinds) == 8
    env.close()
    for weights in ("valley", "valley=0", "valley=11", "canyons=2", "city=x"):
        with pytest.raises(UserError, match="--kind-weights"):
            TrainRequest(method="dagger", worlds="stream", kind_weights=weights).validated()
    with pytest.raises(UserError, match="stay as built"):
        TrainRequest(method="dagger", worlds="fixed", kind_weights="city=2").validated()
