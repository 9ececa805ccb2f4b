"""Side-by-side videos of the same episode under two methods (`embodisteer demo`: EE | EmbodiSteer per arm).

Each view is the scene camera at 640 x 480, labelled with the arm, the method, the time and the outcome; the arm's
collision sphere nearest the obstacles is drawn in, coloured by its clearance (green: outside the margin, orange:
inside it, red: penetrating), and a step with an obstacle contact gets a red frame and a CONTACT banner.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from lerobot_embodisteer.sim.episode import EpisodeHook, EpisodeRecord, Transition

__all__ = ["VIEW_SIZE", "LabelledFrames", "record_pair", "side_by_side"]

VIEW_SIZE = (480, 640)  # (height, width) of each view
_GREEN, _ORANGE, _RED = (0.1, 0.8, 0.2, 0.9), (1.0, 0.6, 0.0, 0.9), (0.9, 0.05, 0.05, 0.95)


def _font(size: int) -> ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size)
    except TypeError:  # Pillow < 10.1: the bitmap font, one size
        return ImageFont.load_default()


class LabelledFrames(EpisodeHook):
    """Renders env 0 after its reset and every step, with the closest-sphere marker and the labels."""

    def __init__(self, title: str, fps: int = 10) -> None:
        self.title, self.fps, self.margin = title, fps, 0.0
        self.frames: list[np.ndarray] = []
        self.contact_steps: list[int] = []
        self.record: EpisodeRecord | None = None

    def _frame(self, env, t: int, contact: bool) -> None:
        sim = env.unwrapped
        closest = sim.closest_sphere()
        markers, clear_text = [], ""
        if closest is not None:
            centre, radius, clearance = closest
            rgba = _RED if clearance < 0 else _ORANGE if clearance < self.margin else _GREEN
            markers.append((centre, radius * 1.05, rgba))
            clear_text = f"closest sphere {100 * clearance:+.1f} cm"
        img = Image.fromarray(sim.render_frame(*VIEW_SIZE, markers))
        draw = ImageDraw.Draw(img)
        draw.rectangle((0, 0, VIEW_SIZE[1], 58), fill=(0, 0, 0))
        draw.text((10, 6), self.title, fill=(255, 255, 255), font=_font(22))
        draw.text((10, 34), f"t = {t / self.fps:4.1f} s   {clear_text}", fill=(220, 220, 220), font=_font(16))
        if contact:
            draw.rectangle((0, 0, VIEW_SIZE[1] - 1, VIEW_SIZE[0] - 1), outline=(230, 0, 0), width=8)
            draw.text((VIEW_SIZE[1] - 130, 8), "CONTACT", fill=(255, 60, 60), font=_font(22))
        self.frames.append(np.asarray(img))

    def on_reset(self, i: int, env, obs: dict, info: dict) -> None:
        """The first frame."""
        if i == 0:
            self.margin = env.unwrapped.scene.safety_margin  # the episode's scene is drawn at reset
            self._frame(env, 0, False)

    def on_step(self, i: int, env, tr: Transition) -> None:
        """One frame per step; a contact step is marked."""
        if i == 0:
            contact = bool(tr.info.get("collision"))
            if contact:
                self.contact_steps.append(tr.t)
            self._frame(env, tr.t + 1, contact)

    def on_end(self, i: int, env, record: EpisodeRecord) -> None:
        """Stamp the outcome on the last frame."""
        if i != 0 or not self.frames:
            return
        self.record = record
        outcome = (
            "SUCCESS" if record.success else "CONTACT: failed" if record.collision else "not done in time"
        )
        colour = (40, 200, 60) if record.success else (230, 40, 40)
        img = Image.fromarray(self.frames[-1])
        ImageDraw.Draw(img).rectangle((0, VIEW_SIZE[0] - 44, VIEW_SIZE[1], VIEW_SIZE[0]), fill=colour)
        ImageDraw.Draw(img).text((10, VIEW_SIZE[0] - 38), outcome, fill=(255, 255, 255), font=_font(26))
        self.frames[-1] = np.asarray(img)


def side_by_side(left: list[np.ndarray], right: list[np.ndarray]) -> list[np.ndarray]:
    """Two frame lists as one, views next to each other; the shorter episode holds its last frame."""
    n = max(len(left), len(right))
    pad = lambda fr: fr + [fr[-1]] * (n - len(fr))  # noqa: E731
    gap = np.full((VIEW_SIZE[0], 8, 3), 255, dtype=np.uint8)
    return [np.concatenate([a, gap, b], 1) for a, b in zip(pad(left), pad(right), strict=True)]


def record_pair(
    runner,
    task: str,
    robot: str,
    obstacles: str,
    seed: int,
    out: Path,
    protocol: str,
    methods=("ee", "embodisteer"),
) -> dict:
    """One episode per method on the same seed -> OUT/side_by_side_<robot>_<seed>.mp4, a GIF and a still (PNG)."""
    import gymnasium as gym
    from lerobot.utils.io_utils import write_video

    from lerobot_embodisteer.embodiment.registry import robot_name
    from lerobot_embodisteer.sim.control import control_mode_for
    from lerobot_embodisteer.sim.episode import run_episodes
    from lerobot_embodisteer.sim.protocol import get_protocol
    from lerobot_embodisteer.sim.registration import gym_id

    proto, label = get_protocol(protocol), robot_name(robot)
    views = []
    for method in methods:
        env = gym.make(
            gym_id(task),
            robot=robot,
            obstacles=obstacles,
            control_mode=control_mode_for(method, robot),
            min_obstacles=1,
            protocol=protocol,
            max_episode_steps=proto.horizon_steps(task),
        )
        runner.configure(method, robot, proto.task_guidance(task))
        hook = LabelledFrames(f"{label}  |  {'EmbodiSteer' if method == 'embodisteer' else method.upper()}")
        labels = {"task": task, "robot": label, "method": method, "obstacles": obstacles}
        run_episodes([env], runner, [seed], labels, [hook])
        env.close()
        views.append(hook)
    frames = side_by_side(views[0].frames, views[1].frames)
    out.mkdir(parents=True, exist_ok=True)
    stem = out / f"side_by_side_{label}_{seed}"
    write_video(stem.with_suffix(".mp4"), frames, fps=10)
    # The still: the first contact of the left (EE) episode if it has one, else its last frame.
    still = min(views[0].contact_steps[0] + 1, len(frames) - 1) if views[0].contact_steps else len(frames) - 1
    Image.fromarray(frames[still]).save(stem.with_suffix(".png"))
    small = [Image.fromarray(f).resize((f.shape[1] // 3, f.shape[0] // 3)) for f in frames[::5]]
    small[0].save(stem.with_suffix(".gif"), save_all=True, append_images=small[1:], duration=500, loop=0)
    return {
        "mp4": str(stem.with_suffix(".mp4")),
        "png": str(stem.with_suffix(".png")),
        "gif": str(stem.with_suffix(".gif")),
        "seed": seed,
        **{
            m: {"success": v.record.success, "collision": v.record.collision}
            for m, v in zip(methods, views, strict=True)
        },
    }
