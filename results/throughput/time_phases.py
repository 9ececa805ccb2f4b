"""Where one evaluation's time goes, per phase, on one core, without cProfile's per-call overhead: wall-clock timers
wrapped around the phases' functions (inclusive times; the table subtracts nested phases).

Usage: HF_HUB_OFFLINE=1 .venv/bin/python results/throughput/time_phases.py OUT_DIR [--robot=ur5] [--episodes=4]
Prints a Markdown table (seconds per episode, %) and writes OUT_DIR/episodes.jsonl and OUT_DIR/phases.json.
The code measured is the `lerobot_embodisteer` on the import path (PYTHONPATH=<a tree> times another tree).
"""

from __future__ import annotations

import argparse
import functools
import json
import time
from collections import defaultdict
from pathlib import Path

import torch

T: dict[str, float] = defaultdict(float)  # exclusive seconds per phase (nested phases subtracted)
N: dict[str, int] = defaultdict(int)
_STACK: list[float] = []  # per open timed call: the seconds its nested timed calls took


def _wrap(owner, name: str, label: str) -> None:
    fn = getattr(owner, name)

    @functools.wraps(fn)
    def timed(*args, **kwargs):
        _STACK.append(0.0)
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            dt = time.perf_counter() - t0
            inner = _STACK.pop()
            T[label] += dt - inner
            N[label] += 1
            if _STACK:
                _STACK[-1] += dt

    setattr(owner, name, timed)


def main() -> None:
    """Run the slice with the timers and print the breakdown."""
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--robot", default="ur5")
    ap.add_argument("--methods", default="ee,embodisteer")
    ap.add_argument("--episodes", type=int, default=4)
    ap.add_argument("--batch", type=int, default=4)
    a = ap.parse_args()
    torch.set_num_threads(1)
    import gymnasium as gym
    import mujoco
    from lerobot.policies.diffusion import modeling_diffusion

    from lerobot_embodisteer.eval import rollout
    from lerobot_embodisteer.eval.runner import evaluate
    from lerobot_embodisteer.policy import modeling_embodisteer
    from lerobot_embodisteer.sim import drivers, env, episode

    # mj_step is looked up on the module at every call (drivers, env), so wrapping the attribute times every substep.
    _wrap(mujoco, "mj_step", "physics")
    _wrap(env.EmbodiSteerEnv, "_robot_obstacle_contact", "contacts")
    _wrap(env.EmbodiSteerEnv, "finger_contacts", "contacts")
    _wrap(drivers.ArmDriver, "solve", "ik")
    _wrap(env.EmbodiSteerEnv, "_obs", "obs")
    _wrap(env.EmbodiSteerEnv, "_info", "info")
    _wrap(env.EmbodiSteerEnv, "step", "env_step")
    _wrap(env.EmbodiSteerEnv, "reset", "env_reset")
    _wrap(gym, "make", "env_make")
    _wrap(modeling_diffusion.DiffusionConditionalUnet1d, "forward", "unet")
    _wrap(modeling_embodisteer, "steer_chunk", "steer_chunk")  # called by its imported name
    _wrap(rollout.PolicyRunner, "act_batch", "policy")
    _wrap(episode, "run_episodes", "episodes")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    import lerobot_embodisteer

    ckpt = Path(lerobot_embodisteer.__file__).parent / "assets/policies/place"
    runner = rollout.PolicyRunner(ckpt, "cpu", [])
    methods = a.methods.split(",")
    t0, c0 = time.perf_counter(), time.process_time()
    evaluate(None, out, ["place"], [a.robot], methods, ["protocol"], a.episodes, 10000,
             progress=False, runner=runner, batch_size=a.batch)  # fmt: skip
    total, cpu = time.perf_counter() - t0, time.process_time() - c0
    n_ep = a.episodes * len(methods)
    steps = N["env_step"]
    labels = {
        "physics": "MuJoCo physics (mj_step substeps, incl. the 10 settling steps at reset)",
        "contacts": "contact / fixture checks (robot-obstacle, arm-fixture, finger)",
        "ik": "IK of the EE baselines (env side)",
        "obs": "observation building",
        "info": "step info (incl. sphere clearance)",
        "env_step": "env step, rest (action checks, task reward, Python)",
        "env_make": "env construction (model compile, arm load)",
        "env_reset": "env reset, rest (layout draw, home IK)",
        "unet": "policy: denoiser U-Net (16 DDIM steps per chunk)",
        "steer_chunk": "policy: steering (lift, FK, clearance, CBF) + DDIM scheduler",
        "policy": "policy: pre/post-processing, queues",
        "episodes": "episode loop (records, hooks)",
    }
    ph = {text: T[key] for key, text in labels.items()}
    ph["rest (evaluate: files, bookkeeping)"] = total - sum(ph.values())
    rows = [f"| {k} | {v / n_ep:.3f} | {100 * v / total:.1f} |" for k, v in ph.items()]
    print(f"total_s {total:.2f} episodes {n_ep} env_steps {steps} policy_calls {N['policy']} "
          f"unet_calls {N['unet']} eps_per_min {60 * n_ep / total:.2f} cpu_s {cpu:.2f}")  # fmt: skip
    print("| phase | s / episode | % |\n|---|---|---|")
    print("\n".join(rows))
    print(f"| **total** | {total / n_ep:.3f} | 100 |")
    (out / "phases.json").write_text(
        json.dumps({"total_s": total, "cpu_s": cpu, "phases": ph, "calls": dict(N)}, indent=1)
    )


if __name__ == "__main__":
    main()
