"""Evaluate a wrist-RGB policy with the obstacles invisible to every camera (collisions unchanged).

    python scripts/hidden_obstacles.py --checkpoint CKPT --task lever --robots ur5,panda,xarm6 \
        --methods ee,embodisteer --episodes 10 --out outputs/hidden

Tells whether a wrist-image policy fails with obstacles because its arm meets them or because it *sees* them: its
demos were recorded without obstacles, so a box in the wrist view is outside their distribution. Every cuboid
the layout places keeps its pose, size and collisions; only its colour's alpha is set to 0 after each
`apply_cuboids`, so no camera renders it. Rows as `embodisteer eval` writes them (OUT/episodes.jsonl, summary.json).
"""

from __future__ import annotations

import argparse

from lerobot_embodisteer.eval.runner import evaluate
from lerobot_embodisteer.sim import env as env_module
from lerobot_embodisteer.sim import episode_obstacles, world


def hide_obstacles() -> None:
    """Make every obstacle geom transparent each time a layout is applied (the env and the reset path)."""
    shown = world.apply_cuboids

    def apply_hidden(w, scene) -> None:
        shown(w, scene)
        m = w.model
        ids = [i for i in range(m.ngeom) if (m.geom(i).name or "").startswith("obstacle")]
        m.geom_rgba[ids, 3] = 0.0

    episode_obstacles.apply_cuboids = apply_hidden
    env_module.apply_cuboids = apply_hidden


def main() -> None:
    """Parse the arguments and evaluate with hidden obstacles."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--task", default="lever")
    ap.add_argument("--robots", default="ur5,panda,xarm6")
    ap.add_argument("--methods", default="ee,embodisteer")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=10000)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    hide_obstacles()
    rows = evaluate(
        a.checkpoint, a.out, [a.task], a.robots.split(","), a.methods.split(","), ["protocol"],
        n_episodes=a.episodes, seed=a.seed, batch_size=10, progress=False,
    )  # fmt: skip
    for r in rows:
        print(r["robot"], r["method"], f"TSR {r['tsr']:.1f} COR {r['cor']:.1f} ({r['n_episodes']} episodes)")


if __name__ == "__main__":
    main()
