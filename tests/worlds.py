"""Small analytic worlds for tests: written to a temp folder as a scene TOML, mesh and mission."""

from __future__ import annotations

from pathlib import Path

import trimesh


def write_world(folder: Path, boxes: list[tuple[tuple[float, float, float], tuple[float, float, float]]],
                start=(40.0, 0.0), target=(760.0, 0.0), bounds=((0, -300, -5), (800, 300, 300)),
                altitude=40.0, episodes=4, name="test") -> tuple[Path, Path]:
    """Ground plus boxes (centre, size); one flight path from start to target. Returns
    (scene_toml, mission_toml)."""
    (x0, y0, z0), (x1, y1, z1) = bounds
    ground = trimesh.creation.box(extents=(x1 - x0 + 400, y1 - y0 + 400, 2.0))
    ground.apply_translation(((x0 + x1) / 2, (y0 + y1) / 2, -1.0))
    parts = [ground]
    for centre, size in boxes:
        b = trimesh.creation.box(extents=size)
        b.apply_translation(centre)
        parts.append(b)
    trimesh.util.concatenate(parts).export(folder / f"{name}.glb")
    scene = folder / f"{name}.toml"
    scene.write_text(f'name = "{name}"\nmesh = "{name}.glb"\n'
                     f'[bounds]\nmin = [{x0}, {y0}, {z0}]\nmax = [{x1}, {y1}, {z1}]\n')
    mission = folder / f"{name}-mission.toml"
    mission.write_text(
        f'name = "{name}"\nscene = "{name}.toml"\naltitude_m = {altitude}\nepisodes = {episodes}\n'
        f'[randomisation]\nstart_offset_m = 5\nheading_jitter_deg = 3\n'
        f'[[paths]]\nname = "a"\nstart = [{start[0]}, {start[1]}]\nheading_deg = 0\n'
        f'target = [{target[0]}, {target[1]}]\nexpected = [[{start[0]}, {start[1]}], [{target[0]}, {target[1]}]]\n')
    return scene, mission
