"""The relative-range statistics (windowing, base frame, errors) and the compact checkpoint export."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import torch
from safetensors.torch import load_file

from lerobot_embodisteer.policy.export import export_compact
from lerobot_embodisteer.policy.relative_stats import relative_ranges


def _write(root, states, actions, episodes):
    (root / "data" / "chunk-000").mkdir(parents=True)
    frame = [int(np.sum(episodes[:i] == e)) for i, e in enumerate(episodes)]
    df = pd.DataFrame(
        {
            "observation.state": list(np.asarray(states, np.float32)),
            "action": list(np.asarray(actions, np.float32)),
            "episode_index": episodes,
            "frame_index": frame,
        }
    )
    df.to_parquet(root / "data" / "chunk-000" / "file-000.parquet")


def test_ranges_are_windowed_inside_episodes_and_in_the_base_frame(tmp_path):
    # Episode 0 moves +x by 1 cm per frame with the tool turned 90 deg about z; episode 1 sits 1 m away, still.
    yaw = np.array([0.0, 0.0, np.pi / 2])
    ep0 = [[0.01 * t, 0.0, 0.0, *yaw, 0.02] for t in range(4)]
    ep1 = [[1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.08] for _ in range(3)]
    states = np.array(ep0 + ep1)
    _write(tmp_path, states, states, np.array([0, 0, 0, 0, 1, 1, 1]))
    r = relative_ranges(tmp_path, horizon=3, n_obs_steps=2, action_source="action")
    # +x in the world is -y in a frame turned by +90 deg about z; at most 2 frames ahead (3-frame window from t),
    # never across the episode boundary (the 1 m jump would show up as 1 m).
    assert np.allclose(r["action_pos_min"], [0.0, -0.02, 0.0], atol=1e-6)
    assert np.allclose(r["action_pos_max"], [0.0, 0.0, 0.0], atol=1e-6)
    # The observation window looks one frame back: +1 cm in y of the turned frame, the first frame repeated.
    assert np.allclose(r["obs_pos_max"], [0.0, 0.01, 0.0], atol=1e-6)
    assert np.allclose(r["obs_pos_min"], [0.0, 0.0, 0.0], atol=1e-6)
    assert r["grip_min"][0] == pytest.approx(0.02) and r["grip_max"][0] == pytest.approx(0.08)
    assert np.allclose(r["abs_pos_min"], [0, 0, 0]) and np.allclose(r["abs_pos_max"], [1, 1, 1])
    # future_state: the targets are the states one frame later.
    f = relative_ranges(tmp_path, horizon=1, n_obs_steps=1, action_source="future_state")
    assert np.allclose(f["action_pos_min"], [0.0, -0.01, 0.0], atol=1e-6)


def test_ranges_reject_wrong_shapes_and_non_datasets(tmp_path):
    _write(tmp_path, np.zeros((3, 7)), np.zeros((3, 6)), np.zeros(3, dtype=int))
    with pytest.raises(ValueError, match="7-D observation.state and action, got 7 and 6"):
        relative_ranges(tmp_path, 4, 2, "action")
    with pytest.raises(FileNotFoundError, match="LeRobotDataset v3 root"):
        relative_ranges(tmp_path / "nothing", 4, 2, "action")


def test_compact_export_halves_weight_matrices_and_loads(tiny_checkpoint, tmp_path):
    from lerobot_embodisteer.policy import EmbodiSteerPolicy

    dst = export_compact(tiny_checkpoint, tmp_path / "compact", provenance="trained in a test")
    src_t, dst_t = load_file(tiny_checkpoint / "model.safetensors"), load_file(dst / "model.safetensors")
    assert src_t.keys() == dst_t.keys()
    for k, v in src_t.items():
        matrix = v.is_floating_point() and v.dim() >= 2
        assert dst_t[k].dtype == (torch.float16 if matrix else v.dtype), k
    assert dst_t["action_codec.pos_min"].dtype == torch.float32  # normalisation ranges stay exact
    assert "## Provenance" in (dst / "README.md").read_text()
    a = EmbodiSteerPolicy.from_pretrained(tiny_checkpoint)
    b = EmbodiSteerPolicy.from_pretrained(dst)
    for (k, pa), (_, pb) in zip(a.state_dict().items(), b.state_dict().items(), strict=True):
        assert pb.dtype == pa.dtype and torch.allclose(pa, pb, atol=2e-3 * (1 + float(pa.abs().max()))), k
    with pytest.raises(FileNotFoundError, match="not a checkpoint folder"):
        export_compact(tmp_path, tmp_path / "x")
