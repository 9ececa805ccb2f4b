"""Padded spheres enclose the collision meshes: the pads' math against a box whose corners are known, the nine
arms' shipped pads against a fresh surface sample, and the sphere file's `pad` field read, written and refused."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from lerobot_embodisteer.embodiment.checks import THRESHOLDS, link_overhangs
from lerobot_embodisteer.embodiment.descriptor import DescriptorError
from lerobot_embodisteer.embodiment.link_geometry import gripper_mesh, link_meshes
from lerobot_embodisteer.embodiment.registry import list_robots
from lerobot_embodisteer.embodiment.robot import GRIPPER_LINK, load_embodiment
from lerobot_embodisteer.embodiment.sphere_pad import SAMPLE_SLACK, link_pads
from lerobot_embodisteer.embodiment.spheres import LinkSpheres, read_spheres, write_spheres

# The largest per-link overhang of the shipped sphere sets (m): 2.9 cm (iiwa7's fixed base) when they were padded.
MAX_OVERHANG_M = 0.03


def test_a_box_around_one_sphere_is_padded_to_its_corners():
    box = trimesh.creation.box(extents=[0.2, 0.1, 0.04])
    half_diagonal = float(np.linalg.norm([0.1, 0.05, 0.02]))
    overhang, pads = link_pads(box, np.zeros((1, 3)), np.array([0.05]))
    assert overhang == pytest.approx(half_diagonal - 0.05)
    assert pads == pytest.approx([half_diagonal - 0.05 + SAMPLE_SLACK])
    # Two spheres, one per half: each is padded to the corners of its own half (the quarter-box diagonal), not
    # to the whole box's.
    centers = np.array([[-0.05, 0.0, 0.0], [0.05, 0.0, 0.0]])
    overhang, pads = link_pads(box, centers, np.array([0.05, 0.05]))
    corner = float(np.linalg.norm([0.05, 0.05, 0.02]))
    assert pads == pytest.approx([corner - 0.05 + SAMPLE_SLACK] * 2) and overhang == pytest.approx(
        corner - 0.05
    )
    # A sphere that already contains the box has no overhang (its pad is the slack alone).
    overhang, pads = link_pads(box, np.zeros((1, 3)), np.array([0.2]))
    assert overhang == 0.0 and pads == pytest.approx([SAMPLE_SLACK])


@pytest.mark.parametrize("robot", list_robots())
def test_shipped_pads_enclose_every_link_mesh(robot):
    emb = load_embodiment(robot)
    assert set(emb.spheres.pads) == set(emb.spheres.links), "every link of the shipped file carries pads"
    meshes = link_meshes(emb)
    bare, padded = link_overhangs(emb, meshes, seed=11)
    assert max(bare.values()) <= MAX_OVERHANG_M, bare
    assert max(padded.values()) <= THRESHOLDS["padded_overhang_max_m"], padded
    # Every vertex (in both samples) lies inside the padded set exactly, up to the file's rounding.
    meshes[GRIPPER_LINK] = gripper_mesh(emb.gripper)
    for link, (centers, radii) in emb.spheres.links.items():
        v = np.asarray(meshes[link].vertices)
        excess = np.linalg.norm(v[:, None] - centers[None], axis=2) - (radii + emb.spheres.pads[link])[None]
        assert excess.min(axis=1).max() <= 0.0, link
    kin, padded_kin = emb.kinematics(), emb.kinematics(padded=True)
    grown = (padded_kin.sphere_radius - kin.sphere_radius).double().numpy()
    assert np.allclose(grown, emb.sphere_pads(), atol=1e-6) and (grown > 0).all()


def test_pads_round_trip_and_bad_pads_are_refused(tmp_path):
    spheres = LinkSpheres(
        {"a": (np.zeros((2, 3)), np.array([0.02, 0.03]))}, pads={"a": np.array([0.011, 0.0])}
    )
    path = tmp_path / "s.yaml"
    write_spheres(path, spheres)
    back = read_spheres(path)
    # Written rounded up (the centre and radius are rounded to 0.1 mm), never down.
    assert (back.pads["a"] >= spheres.pads["a"]).all() and (back.pads["a"] - spheres.pads["a"] <= 3e-4).all()
    path.write_text(
        "collision_spheres:\n  a:\n  - {center: [0, 0, 0], radius: 0.02, pad: 0.01}\n  - {center: [0, 0, 0], radius: 0.02}\n"
    )
    with pytest.raises(DescriptorError, match=r"collision_spheres.a: `pad` .*every sphere"):
        read_spheres(path)
    path.write_text("collision_spheres:\n  a:\n  - {center: [0, 0, 0], radius: 0.02, pad: -0.01}\n")
    with pytest.raises(DescriptorError, match=r"collision_spheres.a: `pad` must be finite and >= 0"):
        read_spheres(path)
    path.write_text("collision_spheres:\n  a:\n  - {center: [0, 0, 0], radius: 0.02}\n")
    assert read_spheres(path).pads == {}


def test_a_file_without_pads_is_padded_on_load(caplog):
    emb = load_embodiment("ur5")
    stored = emb.sphere_pads().copy()
    emb.set_spheres(LinkSpheres(dict(emb.spheres.links)))
    with caplog.at_level("WARNING"):
        computed = emb.sphere_pads()
    assert "has no pads" in caplog.text and "--pads_only=true" in caplog.text
    assert np.allclose(computed, stored, atol=3e-4)


def test_pads_only_adds_pads_to_a_users_file_and_leaves_the_spheres(tmp_path):
    import yaml

    from lerobot_embodisteer.cli import main
    from lerobot_embodisteer.embodiment.registry import robot_yaml_path

    shipped = load_embodiment("ur5")
    desc = yaml.safe_load(robot_yaml_path("ur5").read_text())
    desc["spheres"] = "spheres/my_ur5.yaml"
    path = tmp_path / "my_ur5.yaml"
    path.write_text(yaml.safe_dump(desc))
    bare = LinkSpheres(dict(shipped.spheres.links))  # the same spheres, no pads
    write_spheres(tmp_path / "spheres" / "my_ur5.yaml", bare)
    gripper_file = shipped.gripper.spheres_path().read_text()
    assert main(["fit-spheres", f"--robots={path}", "--pads_only=true"]) == 0
    back = read_spheres(tmp_path / "spheres" / "my_ur5.yaml")
    assert set(back.pads) == set(back.links) and "overhang_m" in back.metadata
    for link, (c, r) in shipped.spheres.links.items():
        assert np.array_equal(back.links[link][0], c) and np.array_equal(back.links[link][1], r)
        assert np.allclose(back.pads[link], shipped.spheres.pads[link], atol=3e-4)
    assert shipped.gripper.spheres_path().read_text() == gripper_file  # the shared file is left alone
