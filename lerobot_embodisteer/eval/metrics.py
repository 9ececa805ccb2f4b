"""Benchmark metrics (SPEC "Metrics"): TSR = success at any step (%), RWD = max normalised reward in [0, 1],
COR = episodes with any robot-obstacle contact (%); SSR = collision-free success (%), ours: TSR alone does not
say whether an episode was solved cleanly or after touching an obstacle; stops = episodes ended by the arm's
protective stop (%), which the simulator triggers on hard contact (a stopped episode is a failure)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass, field

__all__ = ["EpisodeRecord", "summarize", "SUMMARY_KEYS"]

SUMMARY_KEYS = ("task", "robot", "method", "obstacles")


@dataclass
class EpisodeRecord:
    """One evaluated episode."""

    task: str
    robot: str
    method: str
    obstacles: str
    seed: int
    success: bool
    max_reward: float
    collision: bool
    steps: int
    wall_s: float
    # Lowest hard sphere-to-cuboid distance (m) over the episode's steps; None without an arm or obstacles.
    min_clearance: float | None = None
    # Cuboids in the episode, and those dropped at reset because they touched the arm's start pose.
    n_obstacles: int | None = None
    dropped_obstacles: list[str] = field(default_factory=list)
    # The arm's protective stop ended the episode (contact force or tracking error past the threshold).
    protective_stop: bool = False

    def to_dict(self) -> dict:
        """JSON-able form (one line of episodes.jsonl)."""
        return asdict(self)


def summarize(records: Iterable[EpisodeRecord | dict], keys: tuple[str, ...] = SUMMARY_KEYS) -> list[dict]:
    """Group episodes by `keys` and compute n_episodes, tsr (%), rwd, cor (%), ssr (%) per group (first-seen order)."""
    groups: dict[tuple, list[dict]] = {}
    for r in records:
        d = r.to_dict() if isinstance(r, EpisodeRecord) else dict(r)
        groups.setdefault(tuple(d[k] for k in keys), []).append(d)
    rows = []
    for key, eps in groups.items():
        n = len(eps)
        rows.append(
            {
                **dict(zip(keys, key, strict=True)),
                "n_episodes": n,
                "tsr": 100.0 * sum(bool(e["success"]) for e in eps) / n,
                "rwd": sum(float(e["max_reward"]) for e in eps) / n,
                "cor": 100.0 * sum(bool(e["collision"]) for e in eps) / n,
                "ssr": 100.0 * sum(bool(e["success"]) and not bool(e["collision"]) for e in eps) / n,
                "stops": 100.0 * sum(bool(e.get("protective_stop")) for e in eps) / n,
            }
        )
    return rows
