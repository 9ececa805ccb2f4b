"""Benchmark metrics: TSR = success at any step (%), RWD = max normalised reward in [0, 1],
COR = episodes with any robot-obstacle contact (%); SSR = collision-free success (%), ours: TSR alone does not
say whether an episode was solved cleanly or after touching an obstacle; stops = episodes ended by the arm's
protective stop (%), which the simulator triggers on hard contact (a stopped episode is a failure)."""

from __future__ import annotations

from collections.abc import Iterable

from lerobot_embodisteer.sim.episode import EpisodeRecord

__all__ = ["summarize", "SUMMARY_KEYS"]

SUMMARY_KEYS = ("task", "robot", "method", "obstacles")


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
