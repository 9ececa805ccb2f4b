"""`embodisteer collect` writes what LeRobot records: camera frames as video, named feature components."""

from __future__ import annotations

import json
import os

import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_embodisteer.data.collect import collect_demos
from lerobot_embodisteer.sim.seeds import DEMO_SEEDS_FILE, demo_seeds
from lerobot_embodisteer.sim.tasks import ENV_STATE_NAMES
from lerobot_embodisteer.wrist_camera import read_wrist_fovy


def test_collect_with_images_writes_video_and_names(tmp_path):
    root = tmp_path / "ds"
    before = (os.sched_getscheduler(0), os.sched_getparam(0))
    res = collect_demos(
        "place", 1, root, "local/place_img", image_size=32, seed=7, progress=False, wrist_fovy=120.0
    )
    # As root, LeRobot's video encoder leaves the process on real-time FIFO 99 unless collect restores it.
    assert (os.sched_getscheduler(0), os.sched_getparam(0)) == before
    assert res["saved"] == 1
    assert demo_seeds(root) == (7, 1)  # the layouts an evaluation must not reuse
    assert read_wrist_fovy(root) == 120.0  # the camera the frames came from
    ds = LeRobotDataset("local/place_img", root=root)
    feats = ds.meta.features
    assert feats["observation.images.wrist"]["dtype"] == "video"
    assert list(ds.meta.video_keys) == ["observation.images.wrist"]
    assert feats["observation.environment_state"]["names"] == list(ENV_STATE_NAMES)
    frame = ds[3]
    assert tuple(frame["observation.images.wrist"].shape) == (3, 32, 32)
    assert float(frame["observation.images.wrist"].std()) > 0  # decoded pixels, not a blank frame
    assert sorted(p.name for p in root.iterdir()) == ["data", "meta", "videos"]  # no leftover images/ folder


def _wrist_frames(root, repo_id):
    ds = LeRobotDataset(repo_id, root=root)
    return torch.stack([ds[i]["observation.images.wrist"] for i in range(len(ds))]), ds


def test_collect_among_obstacles_cycles_layouts_and_keeps_the_expert(tmp_path):
    """Demos among the protocol's boxes: the same expert motion (the tool path is free), the boxes in the frames,
    the layouts recorded; episodes alternate over the given layouts."""
    kw = dict(image_size=32, seed=1, progress=False, frames="image")
    plain = collect_demos("lever", 1, tmp_path / "a", "local/a", obstacles=["none"], **kw)
    boxed = collect_demos("lever", 2, tmp_path / "b", "local/b", obstacles=["protocol", "none"], **kw)
    assert plain["saved"] == 1 and boxed["saved"] == 2
    assert json.loads((tmp_path / "b" / DEMO_SEEDS_FILE).read_text())["obstacles"] == ["protocol", "none"]
    img_a, ds_a = _wrist_frames(tmp_path / "a", "local/a")
    img_b, ds_b = _wrist_frames(tmp_path / "b", "local/b")
    n = len(ds_a)
    assert int(ds_b.meta.episodes["length"][0]) == n  # seed 1 among the boxes: episode 0 of b
    act_a = torch.stack([ds_a[i]["action"] for i in range(n)])
    act_b = torch.stack([ds_b[i]["action"] for i in range(n)])
    assert torch.equal(act_a, act_b)  # the scripted expert ignores the boxes and its tool never meets them
    assert (img_a - img_b[:n]).abs().amax() > 0.2  # the boxes are in the wrist camera's view


def test_collect_refuses_an_unknown_layout(tmp_path):
    with pytest.raises(ValueError, match="obstacles"):
        collect_demos("lever", 1, tmp_path / "c", obstacles=["nowhere"], progress=False)
    with pytest.raises(ValueError, match="obstacles"):
        collect_demos("lever", 1, tmp_path / "d", obstacles="protocol", progress=False)
