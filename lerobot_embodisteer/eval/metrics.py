"""Benchmark metrics: TSR = success at any step (%), RWD = max normalised reward in [0, 1],
COR = episodes with any robot-obstacle contact (%); SSR = collision-free success (%), ours: TSR alone does not
say whether an episode was solved cleanly or after touching an obstacle; stops = episodes ended by the arm's
protective stop (%), which the simulator triggers on hard contact (a stopped episode is a failure)."""

from __future__ import annotations

from collections.abc import Iterable

from lerobot_embodisteer.sim.episode import EpisodeRecord

__all__ = ["summarize", "SUMMARY_KEYS"]

SUMMARY_KEYS = ("task", "robot", "method", "obstacles")


def _one(values) -> str | None:
    """The single value of a group (None when absent); mixed values are an error, never averaged away."""
    seen = set(values)
    if len(seen) > 1:
        raise ValueError(
            f"episodes of one summary row ran under different protocols: {sorted(map(str, seen))}"
        )
    return next(iter(seen), None)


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
                # Which rules made the row, and what its episodes' obstacles were: episodes whose layout lost
                # cuboids at reset (only the legacy `random` layout removes any) or started inside the margin.
                "protocol": _one(e.get("protocol") for e in eps),
                "episodes_with_dropped": sum(bool(e.get("dropped_obstacles")) for e in eps),
                "episodes_inside_margin": sum(bool(e.get("started_inside_margin")) for e in eps),
            }
        )
    return rows
