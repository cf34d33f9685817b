"""The geofence drawn into the depth frame: against the z-depth of walls at known distances."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwcli.perception.geofence import Geofence
from fwcli.world.camera import CameraConfig

CAM = CameraConfig()
FENCE = Geofence(CAM)
FAR = np.full((CAM.height_px, CAM.width_px), CAM.max_range_m, dtype=np.float32)


def test_a_wall_square_ahead_reads_its_distance_in_every_pixel_that_sees_it():
    # Level, heading east, 120 m from the east wall; the others far off: z-depth is the forward
    # distance, so a wall square to the axis reads 120 m in every pixel.
    seen = FENCE(FAR, (0.0, 0.0, 50.0), 0.0, 0.0, 0.0, (-1000.0, -1000.0, 120.0, 1000.0))
    assert np.allclose(seen, 120.0, atol=1e-3)


def test_an_oblique_wall_is_nearer_on_its_side_and_the_corner_is_where_two_meet():
    # Heading 45 deg between the north (y = 100) and the east (x = 100) walls, from the origin:
    # the central ray (forward component 1) leaves through the corner at t = 100 / cos 45.
    seen = FENCE(FAR, (0.0, 0.0, 50.0), 0.0, 0.0, math.radians(45.0), (-1000.0, -1000.0, 100.0, 100.0))
    h, w = seen.shape
    assert seen[h // 2, w // 2] == pytest.approx(100.0 / math.cos(math.radians(45.0)), rel=0.02)
    # A column left of the axis looks more to the north: the north wall, nearer there than the
    # east wall is on the right; both read 100 / sin(45 + a) (a = the column's angle, left +).
    for u in (20, w - 20):
        a = -math.atan((u + 0.5 - w / 2) / CAM.focal_px)
        assert seen[h // 2, u] == pytest.approx(100.0 / math.cos(math.radians(45.0) - abs(a)) * math.cos(a),
                                                rel=0.02)


def test_what_the_camera_sees_nearer_stays_and_no_estimate_stays_none_beyond_the_walls_reach():
    depth = FAR.copy()
    depth[:, :50] = 40.0
    depth[:, 60:70] = np.nan
    seen = FENCE(depth, (0.0, 0.0, 50.0), 0.0, 0.0, 0.0, (-1000.0, -1000.0, 120.0, 1000.0))
    assert np.all(seen[:, :50] == 40.0) and np.all(seen[:, 50:60] == pytest.approx(120.0, abs=1e-3))
    assert np.allclose(seen[:, 60:70], 120.0, atol=1e-3)  # the fence is known, not sensed
    out_of_reach = FENCE(depth, (0.0, 0.0, 50.0), 0.0, 0.0, 0.0, (-1000.0, -1000.0, 900.0, 1000.0))
    assert np.isnan(out_of_reach[:, 60:70]).all() and np.array_equal(out_of_reach[:, :50], depth[:, :50])


def test_outside_the_area_the_wall_is_at_the_camera():
    seen = FENCE(FAR, (130.0, 0.0, 50.0), 0.0, 0.0, 0.0, (-1000.0, -1000.0, 120.0, 1000.0))
    assert seen.max() == 0.0


class _Frames:
    """An encoder that keeps the frames it is given."""

    latent_dim = 4

    def __init__(self):
        self.frames = []

    def __call__(self, depth):
        self.frames.append(depth)
        return np.zeros(self.latent_dim, dtype=np.float32)


def test_a_training_env_with_the_geofence_encodes_the_fenced_frame_and_without_it_the_cast_one():
    from fwcli.env import FixedWingAvoidEnv

    fenced, cast = _Frames(), _Frames()
    for encoder, geofence in ((fenced, True), (cast, False)):
        env = FixedWingAvoidEnv("valley", encoder=encoder, geofence=geofence)
        env.reset(seed=0, options={"episode": 0})
        obs = env.sim.observe()
    assert np.array_equal(cast.frames[0], obs.depth)
    assert np.array_equal(fenced.frames[0], Geofence(CAM).of(obs))
    assert obs.bounds_xy == (env.sim.scene.bounds_min[0], env.sim.scene.bounds_min[1],
                             env.sim.scene.bounds_max[0], env.sim.scene.bounds_max[1])


def test_a_policy_trained_with_the_geofence_flies_with_it_and_the_option_turns_it_on_or_off(tmp_path):
    import json

    from fwcli.errors import UserError
    from fwcli.methods.ipo import ActorCritic
    from fwcli.methods.registry import make_method
    from fwcli.models import find_policy
    from fwcli.perception.weights import save_weights

    manifest = json.loads(find_policy("dagger").with_name("dagger.json").read_text())
    cfg = manifest["config"]
    save_weights(ActorCritic(cfg["state_dim"], 8, cfg["hidden"]), tmp_path / "gf",
                 {**manifest, "config": {**cfg, "geofence": True}})
    assert isinstance(make_method("dagger", options={"weights": str(tmp_path / "gf")}).geofence, Geofence)
    assert make_method("dagger", options={"weights": str(tmp_path / "gf"), "geofence": False}).geofence is None
    assert isinstance(make_method("dagger", options={"geofence": True}).geofence, Geofence)
    with pytest.raises(UserError, match="geofence is true or false"):
        make_method("dagger", options={"geofence": "yes"})
