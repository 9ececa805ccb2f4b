"""Actions of a checkpoint on fixed seeded rollouts, as JSON: the reference a LeRobot upgrade must reproduce.

    python scripts/checkpoint_actions.py CKPT OUT.json

Uses only APIs that LeRobot 0.6.1 and 0.7.x share (config / policy / processor loading) and drives the
simulator directly, so the same file runs under both versions; `tests/policy/test_checkpoint_compat.py`
compares the current install's actions for the embedded checkpoint with the file written under 0.6.1.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from lerobot.utils.constants import OBS_ENV_STATE, OBS_STATE

from lerobot_embodisteer.obs_keys import OBS_D_SAFE, OBS_JOINT_POS, OBS_OBSTACLES

# (robot, method, obstacles, env control mode, seed): the Cartesian output, an EE baseline, unguided joint
# lifting and EmbodiSteer on a 6-DoF and a 7-DoF arm.
CASES = [
    ("floating", "none", "none", "ee", 0),
    ("ur5", "ee", "random", "joint", 1),
    ("panda", "joint", "none", "joint", 2),
    ("ur5", "embodisteer", "random", "joint", 3),
    ("panda", "embodisteer", "random", "joint", 4),
]
STEPS = 20  # two and a half chunks of the embedded checkpoint (n_action_steps 8)
_KEYS = {
    "agent_pos": OBS_STATE,
    "environment_state": OBS_ENV_STATE,
    "joint_pos": OBS_JOINT_POS,
    "obstacles": OBS_OBSTACLES,
    "d_safe": OBS_D_SAFE,
}


def rollout_actions(
    ckpt: str | Path,
    cases=CASES,
    steps: int = STEPS,
    overrides: list[str] = (),
    env_kwargs: dict | None = None,
) -> list[dict]:
    """Every action of `steps` control steps for each case, with the diffusion noise seeded per case.

    overrides / env_kwargs: extra policy config overrides and env options (none under LeRobot 0.6.1)."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import make_pre_post_processors

    import lerobot_policy_embodisteer  # noqa: F401  (registers the policy type and the gym ids)
    from lerobot_embodisteer.policy import EmbodiSteerPolicy

    torch.set_num_threads(1)
    out = []
    for robot, method, obstacles, mode, seed in cases:
        over = [f"--steering.method={method}"] + ([f"--steering.robot={robot}"] if method != "none" else [])
        cfg = PreTrainedConfig.from_pretrained(ckpt, cli_overrides=[*over, *overrides])
        cfg.device = "cpu"
        policy = EmbodiSteerPolicy.from_pretrained(ckpt, config=cfg).eval()
        pre, post = make_pre_post_processors(cfg, pretrained_path=str(ckpt))
        env = gym.make(
            "lerobot_embodisteer/Place-v0",
            robot=robot,
            obstacles=obstacles,
            control_mode=mode,
            **(env_kwargs or {}),
        )
        obs, _ = env.reset(seed=seed)
        torch.manual_seed(seed)
        policy.reset()
        actions = []
        for _ in range(steps):
            batch = {_KEYS[k]: torch.from_numpy(np.asarray(v, np.float32))[None] for k, v in obs.items()}
            with torch.inference_mode():
                action = post(policy.select_action(pre(batch)))
            a = action[0].double().cpu().numpy()
            actions.append(a.tolist())
            obs, _, terminated, truncated, _ = env.step(a.astype(np.float32))
            if terminated or truncated:
                break
        env.close()
        out.append(
            {"robot": robot, "method": method, "obstacles": obstacles, "seed": seed, "actions": actions}
        )
    return out


def main(argv: list[str]) -> None:
    """CKPT OUT.json: write the reference actions with the LeRobot / torch versions that made them."""
    import lerobot

    ckpt, dest = argv
    data = {
        "lerobot": lerobot.__version__,
        "torch": torch.__version__,
        "checkpoint": str(ckpt),
        "cases": rollout_actions(ckpt),
    }
    Path(dest).write_text(json.dumps(data))
    print(f"wrote {dest}: {len(data['cases'])} cases")


if __name__ == "__main__":
    main(sys.argv[1:])
