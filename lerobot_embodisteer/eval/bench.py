"""Runtime breakdown per inference call in the paper's form (Appendix B.3), for ee, joint and embodisteer.

Panda, H = 16, 16 DDIM steps, the `cpu` and the paper's U-Net ([64, 128, 256] / [256, 512, 1024]), the arm's ~60+
collision spheres, a 4-cuboid scene, batch 1. The weights are random: the U-Net's cost does not depend on them, and
for the steering they are the worst case (every guided step has an active constraint here, and IK targets are out of
reach so it never stops early). Runs on --policy.device (cpu by default). The last line printed is one JSON object
with device, base_ms, steering_ms and ratio (for embodisteer; one entry per preset when several are timed).

    embodisteer bench [--preset=cpu,paper] [--policy.device=cpu|cuda] [--repeats=20] [--threads=1] [--compile=true]
    python scripts/bench_steering.py ...   (the same)
"""

from __future__ import annotations

import json
import platform
import statistics
import time

import torch
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

from lerobot_embodisteer.cli_configs import BenchCmd
from lerobot_embodisteer.obs_keys import OBS_JOINT_POS, OBS_OBSTACLES

# LeRobot and the policy are imported inside the functions: `embodisteer --help` must stay fast.

PHASES = ["denoiser", "encoder", "kinematics", "ik", "clearance", "guidance", "steering"]
LABELS = {
    "denoiser": "U-Net + scheduler",
    "encoder": "observation encoder",
    "kinematics": "kinematic mapping",
    "ik": "IK",
    "clearance": "clearance query",
    "guidance": "CBF / guidance",
    "steering": "fused steering step (compiled)",
    "other": "other",
}


def build_policy(device: str, robot: str, scene: str, preset: str) -> tuple:
    """A paper-sized policy with synthetic normalisation ranges, and one observation batch for it."""
    from lerobot.configs.types import FeatureType, PolicyFeature

    from lerobot_embodisteer.embodiment.robot import load_embodiment
    from lerobot_embodisteer.policy import EmbodiSteerConfig, EmbodiSteerPolicy
    from lerobot_embodisteer.scene.obstacles import load_scene

    cfg = EmbodiSteerConfig(
        preset=preset,
        device=device,
        input_features={
            OBS_STATE: PolicyFeature(FeatureType.STATE, (7,)),
            OBS_ENV_STATE: PolicyFeature(FeatureType.ENV, (10,)),
        },
        output_features={ACTION: PolicyFeature(FeatureType.ACTION, (7,))},
    )
    policy = EmbodiSteerPolicy(cfg).to(device).eval()
    policy.action_codec.set_stats([-0.2] * 3, [0.2] * 3, [0.0], [0.085])
    policy.state_codec.set_stats(
        {"obs_pos_min": [-0.02] * 3, "obs_pos_max": [0.02] * 3, "abs_pos_min": [0.2, -0.4, 0.0],
         "abs_pos_max": [0.8, 0.4, 0.6], "grip_min": [0.0], "grip_max": [0.085]}
    )  # fmt: skip
    emb = load_embodiment(robot)
    policy.set_embodiment(emb)
    kin = emb.kinematics(torch.float32, device)
    q0 = torch.tensor(emb.q_start, dtype=torch.float32, device=device)[None]
    st = kin(q0)
    from lerobot_embodisteer.geometry.poses import matrix_to_axis_angle

    state = torch.cat(
        [st.tcp_pos, matrix_to_axis_angle(st.tcp_rot), torch.tensor([[0.04]], device=device)], -1
    )
    sc = load_scene(scene)
    batch = {
        OBS_STATE: state[:, None].repeat(1, cfg.cond_obs_steps, 1),
        OBS_ENV_STATE: torch.zeros(1, cfg.cond_obs_steps, 10, device=device),
        OBS_JOINT_POS: q0,
        OBS_OBSTACLES: torch.tensor(sc.flat_cuboids(max(4, len(sc.cuboids))), device=device)[None],
    }
    return policy, batch


def time_method(policy, batch: dict, method: str, repeats: int, compile: bool = False) -> dict[str, float]:
    """Median per-phase milliseconds of one inference call (after warm-up)."""
    policy.config.steering.method = method
    policy.config.steering.compile = compile
    sync = torch.cuda.synchronize if batch[OBS_STATE].is_cuda else (lambda: None)
    rows = []
    with torch.inference_mode():
        for i in range(repeats + 3):
            sync()
            t0 = time.perf_counter()
            t_enc = time.perf_counter()
            policy.global_conditioning(batch)
            sync()
            enc_ms = 1e3 * (time.perf_counter() - t_enc)
            res = policy.sample_chunk(batch, timings=True)
            sync()
            total = 1e3 * (time.perf_counter() - t0)
            if i >= 3:
                row = {k: res.timings_ms.get(k, 0.0) for k in PHASES}
                row["encoder"] = enc_ms
                row["total"] = total
                row["other"] = total - sum(row[k] for k in PHASES)
                rows.append(row)
    return {k: statistics.median(r[k] for r in rows) for k in [*PHASES, "other", "total"]}


def main(args: BenchCmd | None = None) -> dict:
    """Print the breakdown table(s) and the JSON summary line; returns the summary.

    --preset may list several U-Net sizes (cpu,paper): one table each, and the summary holds one entry per preset.
    """
    args = args or BenchCmd()
    if args.threads:
        torch.set_num_threads(args.threads)
    presets = [p.strip() for p in args.preset.split(",") if p.strip()]
    lines: list[str] = []
    summaries = [_bench_preset(args, preset, lines) for preset in presets]
    summary = summaries[0] if len(summaries) == 1 else {"presets": summaries}
    lines.append(json.dumps(summary))
    text = "\n".join(lines)
    print(text)
    if args.out:
        from pathlib import Path

        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text + "\n")
    return summary


def _bench_preset(args: BenchCmd, preset: str, lines: list[str]) -> dict:
    """Time one U-Net preset; appends its table to lines and returns its summary."""
    from lerobot_embodisteer.scene.obstacles import load_scene

    device = args.policy.device
    robot = args.robots
    torch.manual_seed(0)
    policy, batch = build_policy(device, robot, args.scene, preset)
    n_spheres = policy.embodiment().kinematics().n_spheres
    # Encoding is timed separately and sample_chunk encodes again: subtract it once from "other".
    methods = ["ee", "joint", "embodisteer"]
    results = {m: time_method(policy, batch, m, args.repeats) for m in methods}
    if args.compile:
        methods.append("embodisteer_compiled")
        results["embodisteer_compiled"] = time_method(
            policy, batch, "embodisteer", args.repeats, compile=True
        )
    for r in results.values():
        r["other"] = max(0.0, r["other"] - r["encoder"])
        r["total"] -= r["encoder"]
        # Base policy and steering of the same run: the ratio does not mix measurements.
        r["base"] = r["denoiser"] + r["encoder"]
        r["steer"] = r["total"] - r["base"]
    key = "embodisteer_compiled" if args.compile else "embodisteer"
    base = results[key]["base"]
    device_name = torch.cuda.get_device_name() if device.startswith("cuda") else platform.processor() or "cpu"
    emit = lines.append  # the tables are printed once complete, and optionally saved
    if lines:
        emit("")
    emit(f"# preset {preset} -- {robot}: {policy.embodiment().dof} joints, {n_spheres} spheres, {len(load_scene(args.scene).cuboids)} cuboids; "
          f"H={policy.config.horizon}, {policy.config.num_inference_steps} DDIM steps, U-Net {list(policy.config.down_dims)}; "
          f"device {device} ({device_name}), torch threads {torch.get_num_threads()}, median of {args.repeats}")  # fmt: skip
    emit(f"| component (ms) | {' | '.join(methods)} |")
    emit("|---|" + "---|" * len(methods))
    for k in [*PHASES, "other", "total"]:
        emit(f"| {LABELS.get(k, k)} | " + " | ".join(f"{results[m][k]:.2f}" for m in methods) + " |")
    steering = {m: results[m]["steer"] for m in methods}
    emit(
        "| base policy (U-Net + encoder) | " + " | ".join(f"{results[m]['base']:.2f}" for m in methods) + " |"
    )
    emit("| steering (total - base) | " + " | ".join(f"{steering[m]:.2f}" for m in methods) + " |")
    emit(
        "| ratio steering / base | "
        + " | ".join(f"{steering[m] / results[m]['base']:.3f}" for m in methods)
        + " |"
    )
    summary = {
        "preset": preset,
        "device": device,
        "device_name": device_name,
        "robot": robot,
        "n_spheres": n_spheres,
        "base_ms": round(base, 3),
        "method": key,
        "steering_ms": round(steering[key], 3),
        "ratio": round(steering[key] / base, 4),
        "ik_ms": round(results["ee"]["ik"], 3),
        "total_ms": {m: round(results[m]["total"], 3) for m in methods},
        "steering_ms_by_method": {m: round(v, 3) for m, v in steering.items()},
    }
    return summary


if __name__ == "__main__":
    main()
