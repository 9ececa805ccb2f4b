"""`embodisteer collect` writes what LeRobot records: camera frames as video, named feature components."""

from __future__ import annotations

from lerobot.datasets.lerobot_dataset import LeRobotDataset

from lerobot_embodisteer.data.collect import collect_demos
from lerobot_embodisteer.sim.seeds import demo_seeds
from lerobot_embodisteer.sim.tasks import ENV_STATE_NAMES
from lerobot_embodisteer.wrist_camera import read_wrist_fovy


def test_collect_with_images_writes_video_and_names(tmp_path):
    root = tmp_path / "ds"
    res = collect_demos(
        "place", 1, root, "local/place_img", image_size=32, seed=7, progress=False, wrist_fovy=120.0
    )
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
