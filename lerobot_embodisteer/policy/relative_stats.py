"""Ranges of the UMI-relative quantities of a LeRobot dataset, computed once from its parquet files at train start.

LeRobot's own statistics describe absolute values; the policy normalises *relative* actions and observations,
whose ranges depend on the horizon, so they are computed here with the same windowing the data loader uses.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import torch
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

from lerobot_embodisteer.geometry.poses import axis_angle_to_matrix
from lerobot_embodisteer.policy.configuration_embodisteer import EPISODE_START_OFFSET

__all__ = ["read_episode_columns", "relative_ranges"]


def read_episode_columns(root: Path, columns: list[str]) -> dict[str, np.ndarray]:
    """Columns of every data parquet file (episode order preserved), stacked as float64 arrays."""
    files = sorted((Path(root) / "data").glob("*/*.parquet"))
    if not files:
        raise FileNotFoundError(
            f"no parquet files under {Path(root) / 'data'}: is this a LeRobotDataset v3 root?"
        )
    frames = [pd.read_parquet(f, columns=[*columns, "episode_index", "frame_index"]) for f in files]
    df = pd.concat(frames, ignore_index=True).sort_values(["episode_index", "frame_index"], kind="stable")
    out = {c: np.stack(df[c].to_numpy()).astype(np.float64) for c in columns}
    out["episode_index"] = df["episode_index"].to_numpy()
    return out


def _window(episode: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    # Index of frame t + offset, clamped to t's own episode (the loader pads by repeating edge frames).
    n = len(episode)
    t = np.arange(n)
    starts = np.searchsorted(episode, episode, side="left")
    ends = np.searchsorted(episode, episode, side="right") - 1
    return np.clip(t[:, None] + offsets[None, :], starts[:, None], ends[:, None])


def relative_ranges(
    root: Path,
    horizon: int,
    n_obs_steps: int,
    action_source: str,
    env_state: bool = False,
    memory_steps: int = 0,
) -> dict[str, np.ndarray]:
    """Min/max of relative action positions, relative observation positions, gripper and absolute positions
    (with env_state: also of the object and target positions relative to the latest EE pose; with memory_steps:
    also of the episode's first pose relative to the latest, `mem_pos`)."""
    cols = [
        OBS_STATE,
        *([ACTION] if action_source == "action" else []),
        *([OBS_ENV_STATE] if env_state else []),
    ]
    data = read_episode_columns(root, cols)
    state = data[OBS_STATE]
    target = data[ACTION] if action_source == "action" else state
    if state.shape[1] != 7 or target.shape[1] != 7:
        raise ValueError(
            f"expected 7-D observation.state and action, got {state.shape[1]} and {target.shape[1]}"
        )
    ep = data["episode_index"]
    first = 1 if action_source == "future_state" else 0
    act_idx = _window(ep, np.arange(first, first + horizon))
    # The policy's conditioning window: the remembered episode start (clamped to frame 0, as LeRobot clamps it), then
    # the history.
    obs_idx = _window(ep, np.array([EPISODE_START_OFFSET] * memory_steps + list(range(1 - n_obs_steps, 1))))
    rot = axis_angle_to_matrix(torch.from_numpy(state[:, 3:6])).numpy()  # (N, 3, 3)
    rot_t = rot.transpose(0, 2, 1)

    def rel(points: np.ndarray) -> np.ndarray:  # (N, K, 3) -> base-frame offsets
        return np.einsum("nij,nkj->nki", rot_t, points - state[:, None, :3])

    act_rel = rel(target[act_idx, :3])
    # The recent history keeps its own (small) range: the episode start lies tens of centimetres away.
    obs_rel = rel(state[obs_idx[:, memory_steps:], :3])
    ranges = {}
    if memory_steps:
        mem_rel = rel(state[obs_idx[:, :memory_steps], :3]).reshape(-1, 3)
        ranges["mem_pos_min"], ranges["mem_pos_max"] = mem_rel.min(0), mem_rel.max(0)
    if env_state:
        env = data[OBS_ENV_STATE]
        if env.shape[1] != 14:
            raise ValueError(
                f"expected a 14-D {OBS_ENV_STATE} (object pose, target pose), got {env.shape[1]}-D"
            )
        for name, col in (("obj_pos", 0), ("tgt_pos", 7)):
            r = rel(env[obs_idx, col : col + 3])  # every history frame's pose wrt the latest EE pose
            ranges[f"{name}_min"], ranges[f"{name}_max"] = r.reshape(-1, 3).min(0), r.reshape(-1, 3).max(0)
    return ranges | {
        "action_pos_min": act_rel.reshape(-1, 3).min(0),
        "action_pos_max": act_rel.reshape(-1, 3).max(0),
        "obs_pos_min": obs_rel.reshape(-1, 3).min(0),
        "obs_pos_max": obs_rel.reshape(-1, 3).max(0),
        "grip_min": np.array([min(state[:, 6].min(), target[:, 6].min())]),
        "grip_max": np.array([max(state[:, 6].max(), target[:, 6].max())]),
        "abs_pos_min": state[:, :3].min(0),
        "abs_pos_max": state[:, :3].max(0),
    }
