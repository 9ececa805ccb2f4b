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

from lerobot_embodisteer.sim.episode import EpisodeHook, ProgressHook, Transition, run_episodes
from lerobot_embodisteer.sim.protocol import DEFAULT_PROTOCOL, get_protocol

__all__ = ["RerunRecorder", "clearance_colors", "record_episode"]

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
            centers=rows[:, :3],
            half_sizes=rows[:, 7:10],
            quaternions=quat_xyzw,
            colors=[[140, 140, 160, 160]],
            fill_mode="solid",
        ),
        static=True,
    )


class RerunRecorder(EpisodeHook):
    """Episode hook: logs env `index`'s states, the policy's chunks and the step metrics to a rerun stream."""

    def __init__(self, rec, runner, frames: list | None = None, index: int = 0) -> None:
        self.rec, self.runner, self.frames, self.index = rec, runner, frames, index
        policy = runner.policy
        st = policy.config.steering
        emb = policy.embodiment() if st.uses_arm else None
        self.kin = emb.kinematics(torch.float32, torch.device("cpu")) if emb is not None else None
        self.d_safe = st.d_safe
        self.trail: list[np.ndarray] = []
        self.obstacles = None
        self.chunk = None  # the policy's last chunk already logged
        self.n_chunks = 0

    def on_reset(self, i: int, env, obs: dict, info: dict) -> None:
        """The episode's cuboids and its first state."""
        if i != self.index:
            return
        from lerobot_embodisteer.scene.obstacles import obstacles_from_flat

        _log_obstacles(self.rec, obs["obstacles"])
        if self.kin is not None:
            self.obstacles = obstacles_from_flat(torch.as_tensor(obs["obstacles"]).unsqueeze(0))
        self._log_state(0, env)

    def on_step(self, i: int, env, tr: Transition) -> None:
        """A new chunk (if the policy planned one for this step), then the state and metrics after the step."""
        import rerun as rr

        if i != self.index:
            return
        result = self.runner.policy.last_result
        if result is not None and result is not self.chunk:
            self.rec.set_time("step", sequence=tr.t)
            self._log_chunk(result)
            self.chunk = result
        self._log_state(tr.t + 1, env)
        self.rec.log("metrics/reward", rr.Scalars(tr.reward))
        self.rec.log("metrics/collision", rr.Scalars(float(tr.info["collision"])))

    def _log_state(self, t: int, env) -> None:
        import rerun as rr

        from lerobot_embodisteer.geometry.clearance import sphere_clearance

        rec, sim = self.rec, env.unwrapped
        rec.set_time("step", sequence=t)
        frame = env.render()
        if self.frames is not None:
            self.frames.append(frame)
        rec.log("camera/scene", rr.Image(frame).compress(jpeg_quality=80))
        self.trail.append(sim.tcp_pos().copy())
        rec.log(
            "world/tcp_trail", rr.LineStrips3D([np.array(self.trail)], colors=[[30, 120, 255]], radii=0.003)
        )
        if self.kin is None:
            return
        ks = self.kin(torch.as_tensor(sim.joint_pos(), dtype=torch.float32).unsqueeze(0))
        d, _ = sphere_clearance(ks.sphere_centers, self.kin.sphere_radius, self.obstacles, normals=False)
        d = d[0].numpy()
        d_safe = sim.scene.safety_margin if self.d_safe is None else self.d_safe
        rec.log(
            "world/arm/spheres",
            rr.Points3D(
                ks.sphere_centers[0].numpy(),
                radii=self.kin.sphere_radius.numpy(),
                colors=clearance_colors(d, d_safe),
            ),
        )
        links = torch.cat([ks.joint_origin[0], ks.tcp_pos[0][None]]).numpy()
        rec.log("world/arm/links", rr.LineStrips3D([links], colors=[[90, 90, 90]], radii=0.01))
        rec.log("metrics/min_clearance_m", rr.Scalars(float(d.min())))

    def _log_chunk(self, steered) -> None:
        import rerun as rr

        rec, policy = self.rec, self.runner.policy
        info = policy.last_info
        # The policy's own diagnostics of the chunk it returned (policy.last_info).
        for name in ("active_constraints", "qp_degenerate", "min_clearance_m", "ik_residual_pos_m"):
            if name in info:
                rec.log(f"diagnostics/{name}", rr.Scalars(float(info[name][0])))
        base = _base_chunk(policy, self.runner.last_batch, policy.last_noise[:1])
        for name, chunk, color in (("steered", steered, [0, 200, 0]), ("base", base, [220, 0, 220])):
            pts = chunk.ee_pos[0].numpy()
            rec.log(f"world/chunk/{name}", rr.LineStrips3D([pts], colors=[color], radii=0.004))
            rec.log(f"world/chunk/{name}_points", rr.Points3D(pts, colors=[color], radii=0.007))
        if self.n_chunks == 0 and steered.trace_ee_pos is not None:
            _log_denoising(rec, steered.trace_ee_pos[:, 0].numpy())
        self.n_chunks += 1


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
    protocol: str = DEFAULT_PROTOCOL,
) -> dict:
    """Roll out one episode with `runner` (a PolicyRunner) and log it to `path`; returns the episode record.

    The episode is the one `embodisteer eval --batch_size 1` runs for this seed (the same loop and noise)."""
    from tqdm import tqdm

    from lerobot_embodisteer.sim.control import policy_env

    runner.configure(method, robot, get_protocol(protocol).task_guidance(task))
    policy = runner.policy
    env = policy_env(task, robot, method, obstacles, policy.config, protocol, render_size=render_size,
                     min_obstacles=1 if obstacles == "random" else 0)  # fmt: skip
    path = Path(path)
    rec = _open_recording(path, f"{task}-{robot}-{method}-{obstacles}-{seed}")
    recorder = RerunRecorder(rec, runner, frames)
    bar = tqdm(
        total=env.spec.max_episode_steps,
        desc=f"record {task}/{robot}/{method}",
        unit="step",
        disable=not progress,
    )
    progress_hook = ProgressHook(lambda t, limit: bar.update())
    labels = {"task": task, "robot": robot, "method": method, "obstacles": obstacles}
    policy.record_trace = True
    try:
        record = run_episodes([env], runner, [seed], labels, [recorder, progress_hook])[0]
    finally:
        bar.close()
        policy.record_trace = False
        env.close()
        rec.flush()
        rec.disconnect()
    return {**record.to_dict(), "chunks": recorder.n_chunks, "rrd": str(path)}


def _open_recording(path: Path, recording_id: str):
    """A rerun recording saved to `path`, with the world frame (z up) and the table logged."""
    import rerun as rr

    rec = rr.RecordingStream("embodisteer", recording_id=recording_id)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec.save(path)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    table = rr.Boxes3D(
        centers=[[0.5, 0.0, -0.01]],
        half_sizes=[[0.6, 0.8, 0.01]],
        colors=[[200, 190, 170]],
        fill_mode="solid",
    )
    rec.log("world/table", table, static=True)
    return rec


def _base_chunk(policy, batch: dict, noise: torch.Tensor):
    # The unsteered Cartesian chunk for the same noise and observation history.
    st = policy.config.steering
    method, kept = st.method, (policy.last_result, policy.last_info, policy.last_noise)
    st.method = "none"
    try:
        policy.predict_action_chunk(batch, noise=noise)
        return policy.last_result
    finally:
        st.method = method
        policy.last_result, policy.last_info, policy.last_noise = kept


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
