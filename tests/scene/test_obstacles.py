"""Scene descriptors and the flat cuboid observation round trip."""

from __future__ import annotations

import pytest
import torch

from lerobot_embodisteer.embodiment.descriptor import DescriptorError
from lerobot_embodisteer.geometry.distance import sphere_obstacle_distance
from lerobot_embodisteer.scene.obstacles import Scene, list_scenes, load_scene, obstacles_from_flat


def test_registered_scenes_load():
    assert "shelf_and_pillar" in list_scenes()
    scene = load_scene("shelf_and_pillar")
    assert len(scene.cuboids) == 4 and scene.obstacles().count == 4


def test_flat_round_trip_gives_same_distances():
    scene = load_scene("shelf_and_pillar")
    flat = torch.tensor(scene.flat_cuboids(max_cuboids=6), dtype=torch.float64)
    assert flat.shape == (60,)
    obs_flat = obstacles_from_flat(flat.expand(3, 60))
    assert obs_flat.box_valid.shape == (3, 6) and obs_flat.box_valid.sum() == 12
    pts = torch.rand(3, 50, 3, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    r = torch.full((50,), 0.01, dtype=torch.float64)
    d_ref, _ = sphere_obstacle_distance(pts, r, scene.obstacles(dtype=torch.float64))
    d_flat, _ = sphere_obstacle_distance(pts, r, obs_flat)
    assert torch.allclose(d_flat[..., :4], d_ref, atol=1e-6)
    assert torch.isinf(d_flat[..., 4:]).all()


def test_bad_scenes_and_observations_are_named():
    with pytest.raises(DescriptorError, match="unknown scene"):
        load_scene("nope")
    with pytest.raises(DescriptorError, match=r"cuboids\[0\].half_extents"):
        Scene.from_dict({"name": "x", "cuboids": [{"xyz": [0, 0, 0], "half_extents": [0.1, 0, 0.1]}]})
    with pytest.raises(DescriptorError, match="unknown field"):
        Scene.from_dict({"name": "x", "boxes": []})
    with pytest.raises(ValueError, match="multiple of 10"):
        obstacles_from_flat(torch.zeros(2, 15))
    with pytest.raises(ValueError, match="NaN"):
        obstacles_from_flat(torch.full((10,), float("nan")))


def test_export_scene_of_the_protocol_layout_round_trips(tmp_path, capsys):
    """The README's rollout example: the protocol's layout (numpy-computed boxes) written as a scene and read back."""
    from lerobot_embodisteer.cli import main
    from lerobot_embodisteer.scene.obstacles import load_scene

    out = tmp_path / "cell.yaml"
    assert main(["export-scene", "--tasks=place", "--robots=ur5", "--seed=1", f"--out={out}"]) == 0
    scene = load_scene(out)
    assert len(scene.cuboids) == 3 and scene.safety_margin == 0.03  # place_row: the room it leaves the tool
