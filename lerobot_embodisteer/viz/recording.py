"""Record one simulated episode as a rerun `.rrd` file (headless: written to disk, open with `rerun FILE.rrd`).

Entities (timeline `step`, the 10 Hz control step):
- `world/obstacles`: the episode's cuboids;
- `world/arm/spheres`: the arm's collision spheres coloured by clearance (red: penetrating, orange: inside
  d_safe, green: clear); `world/arm/links`: the joint-frame polyline up to the TCP;
- `world/tcp_trail`: where the TCP has been;
- `world/chunk/base` vs `world/chunk/steered`: the base policy's EE targets for the same noise (no steering)
  against the realised ones of the chosen method, updated at every new chunk;
- `world/denoising`: the first chunk's EE positions after each reverse step (timeline `denoise_step`);
- `camera/scene`: the rendered frame; `metrics/*`: min clearance (m), reward, collision.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

__all__ = ["record_episode", "clearance_colors"]

_RED, _ORANGE, _GREEN = np.array([230, 40, 40]), np.array([255, 165, 0]), np.array([60, 180, 75])


def clearance_colors(d: np.ndarray, d_safe: float) -> np.ndarray:
    """Per-sphere RGB (N, 3) uint8: red below 0, orange -> green between 0 and 2 d_safe."""
    t = np.clip(np.asarray(d, dtype=np.float64) / max(2.0 * d_safe, 1e-6), 0.0, 1.0)[:, None]
    rgb = (1 - t) * _ORANGE + t * _GREEN
    rgb[np.asarray(d) < 0] = _RED
    return rgb.astype(np.uint8)


def _log_obstacles(rec, flat: np.ndarray) -> None:
    import rerun as rr

    rows = flat.reshape(-1, 10)
    rows = rows[np.abs(rows[:, 7:]).sum(-1) > 0]  # zero rows are padding
    if len(rows) == 0:
        return
    quat_xyzw = rows[:, [4, 5, 6, 3]]
    rec.log(
        "world/obstacles",
        rr.Boxes3D(
            centers=rows[:, :3], half_sizes=rows[:, 7:10], quaternions=quat_xyzw, colors=[[140, 140, 160, 160]],
            fill_mode="solid",
        ),
        static=True,
    )  # fmt: skip


def record_episode(
    runner,
    task: str,
    robot: str,
    method: str,
    obstacles: str,
    seed: int,
    path: str | Path,
    render_size: tuple[int, int] = (240, 320),
    frames: list | None = None,
    progress: bool = False,
) -> dict:
    """Roll out one episode with `runner` (a PolicyRunner) and log it to `path`; returns the episode record."""
    import gymnasium as gym
    import rerun as rr
    from lerobot.envs.utils import preprocess_observation

    from lerobot_embodisteer.geometry.clearance import sphere_clearance
    from lerobot_embodisteer.scene.obstacles import obstacles_from_flat
    from lerobot_embodisteer.sim.control import control_mode_for, wrist_image_size
    from lerobot_embodisteer.sim.registration import gym_id

    policy = runner.policy
    runner.configure(method, robot)
    st_cfg = policy.config.steering
    env = gym.make(
        gym_id(task), robot=robot, obstacles=obstacles, control_mode=control_mode_for(method, robot),
        image_size=wrist_image_size(runner.policy.config.image_features), render_size=render_size, min_obstacles=1 if obstacles == "random" else 0,
    )  # fmt: skip
    emb = policy.embodiment() if st_cfg.uses_arm else None
    kin = emb.kinematics(torch.float32, torch.device("cpu")) if emb is not None else None

    rec = rr.RecordingStream("embodisteer", recording_id=f"{task}-{robot}-{method}-{obstacles}-{seed}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec.save(path)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("world/table", rr.Boxes3D(centers=[[0.5, 0.0, -0.01]], half_sizes=[[0.6, 0.8, 0.01]],
                                      colors=[[200, 190, 170]], fill_mode="solid"), static=True)  # fmt: skip

    gen = torch.Generator().manual_seed(seed)
    n_rows = st_cfg.n_candidates if method == "ee_sampling" else 1
    noise_shape = (n_rows, policy.config.horizon, 10)
    policy.reset()
    policy.record_trace = True
    obs, info = env.reset(seed=seed)
    _log_obstacles(rec, obs["obstacles"])
    obst_t = obstacles_from_flat(torch.as_tensor(obs["obstacles"]).unsqueeze(0)) if kin is not None else None
    trail: list[np.ndarray] = []
    success = collision = False
    max_reward, n_chunks, steps = 0.0, 0, 0
    limit = env.spec.max_episode_steps
    from tqdm import tqdm

    bar = tqdm(total=limit, desc=f"record {task}/{robot}/{method}", unit="step", disable=not progress)
    try:
        for steps in range(1, limit + 1):
            bar.update()
            rec.set_time("step", sequence=steps - 1)
            frame = env.render()
            if frames is not None:
                frames.append(frame)
            rec.log("camera/scene", rr.Image(frame).compress(jpeg_quality=80))
            tcp = env.unwrapped.tcp_pos()
            trail.append(tcp.copy())
            rec.log(
                "world/tcp_trail", rr.LineStrips3D([np.array(trail)], colors=[[30, 120, 255]], radii=0.003)
            )
            if kin is not None:
                q = torch.as_tensor(env.unwrapped.joint_pos(), dtype=torch.float32).unsqueeze(0)
                ks = kin(q)
                d, _ = sphere_clearance(ks.sphere_centers, kin.sphere_radius, obst_t, normals=False)
                d = d[0].numpy()
                rec.log(
                    "world/arm/spheres",
                    rr.Points3D(ks.sphere_centers[0].numpy(), radii=kin.sphere_radius.numpy(),
                                colors=clearance_colors(d, env.unwrapped.scene.safety_margin if st_cfg.d_safe is None else st_cfg.d_safe)),
                )  # fmt: skip
                links = torch.cat([ks.joint_origin[0], ks.tcp_pos[0][None]]).numpy()
                rec.log("world/arm/links", rr.LineStrips3D([links], colors=[[90, 90, 90]], radii=0.01))
                rec.log("metrics/min_clearance_m", rr.Scalars(float(d.min())))

            batch = policy_batch(runner, obs, preprocess_observation)
            new_chunk = len(policy._queues["action"]) == 0
            noise = torch.randn(noise_shape, generator=gen)
            with torch.inference_mode():
                action = policy.select_action(batch, noise=noise)
                if new_chunk:
                    steered, info = policy.last_result, policy.last_info
                    base = _base_chunk(policy, batch, noise[:1])
                    policy.last_result, policy.last_info = steered, info
            if new_chunk:
                # The policy's own diagnostics of the chunk it returned (policy.last_info).
                for name in ("active_constraints", "qp_degenerate", "min_clearance_m", "ik_residual_pos_m"):
                    if name in info:
                        rec.log(f"diagnostics/{name}", rr.Scalars(float(info[name][0])))
                rec.log(
                    "world/chunk/steered",
                    rr.LineStrips3D([steered.ee_pos[0].numpy()], colors=[[0, 200, 0]], radii=0.004),
                )
                rec.log(
                    "world/chunk/steered_points",
                    rr.Points3D(steered.ee_pos[0].numpy(), colors=[[0, 200, 0]], radii=0.007),
                )
                rec.log(
                    "world/chunk/base",
                    rr.LineStrips3D([base.ee_pos[0].numpy()], colors=[[220, 0, 220]], radii=0.004),
                )
                rec.log("world/chunk/base_points", rr.Points3D(base.ee_pos[0].numpy(), colors=[[220, 0, 220]], radii=0.007))  # fmt: skip
                if n_chunks == 0 and steered.trace_ee_pos is not None:
                    _log_denoising(rec, steered.trace_ee_pos[:, 0].numpy())
                    rec.set_time("step", sequence=steps - 1)
                n_chunks += 1
            act = runner.post(action).squeeze(0).cpu().numpy()
            obs, reward, terminated, truncated, info = env.step(act)
            success |= bool(info["is_success"])
            collision |= bool(info["collision"])
            max_reward = max(max_reward, float(reward))
            rec.log("metrics/reward", rr.Scalars(float(reward)))
            rec.log("metrics/collision", rr.Scalars(float(info["collision"])))
            if terminated or truncated:
                break
    finally:
        bar.close()
        policy.record_trace = False
        env.close()
        rec.flush()
        rec.disconnect()
    return {
        "task": task, "robot": robot, "method": method, "obstacles": obstacles, "seed": seed,
        "success": success, "collision": collision, "max_reward": max_reward, "steps": steps,
        "chunks": n_chunks, "rrd": str(path), "n_obstacles": len(env.unwrapped.scene.cuboids),
    }  # fmt: skip


def policy_batch(runner, obs: dict, preprocess) -> dict:
    """One env observation -> the preprocessed policy batch (as PolicyRunner.act does)."""
    return runner.pre(preprocess(obs))


def _base_chunk(policy, batch: dict, noise: torch.Tensor):
    # The unsteered Cartesian chunk for the same noise and observation history.
    st = policy.config.steering
    method = st.method
    st.method = "none"
    try:
        policy.predict_action_chunk(batch, noise=noise)
        return policy.last_result
    finally:
        st.method = method


def _log_denoising(rec, trace: np.ndarray) -> None:
    """trace (S + 1, H, 3): one LineStrips3D per reverse step on the `denoise_step` timeline."""
    import rerun as rr

    rec.reset_time()
    n = len(trace)
    for k, pts in enumerate(trace):
        rec.set_time("denoise_step", sequence=k)
        shade = int(60 + 195 * k / max(n - 1, 1))
        rec.log("world/denoising", rr.LineStrips3D([pts], colors=[[shade, 80, 255 - shade]], radii=0.003))
        rec.log("world/denoising_points", rr.Points3D(pts, colors=[[shade, 80, 255 - shade]], radii=0.006))
