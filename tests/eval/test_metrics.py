"""TSR / RWD / COR aggregation."""

from __future__ import annotations

from lerobot_embodisteer.eval.metrics import summarize
from lerobot_embodisteer.sim.episode import EpisodeRecord


def test_summarize_groups_and_percentages():
    def rec(method, seed, success, reward, collision):
        return EpisodeRecord("place", "ur5", method, "random", seed, success, reward, collision, 50, 1.0)

    rows = summarize(
        [
            rec("ee", 0, True, 1.0, True),
            rec("ee", 1, False, 0.5, True),
            rec("ee", 2, False, 0.0, False),
            rec("embodisteer", 0, True, 1.0, False),
            rec("embodisteer", 1, True, 0.8, False),
        ]
    )
    assert [r["method"] for r in rows] == ["ee", "embodisteer"]
    ee, es = rows
    assert ee["n_episodes"] == 3 and abs(ee["tsr"] - 100 / 3) < 1e-9 and abs(ee["rwd"] - 0.5) < 1e-9
    assert abs(ee["cor"] - 200 / 3) < 1e-9 and ee["ssr"] == 0.0  # the one success collided
    assert es == {
        "task": "place",
        "robot": "ur5",
        "method": "embodisteer",
        "obstacles": "random",
        "n_episodes": 2,
        "tsr": 100.0,
        "rwd": 0.9,
        "cor": 0.0,
        "ssr": 100.0,
        "stops": 0.0,
        "protocol": None,
        "episodes_with_dropped": 0,
        "episodes_inside_margin": 0,
    }


def test_bench_prints_breakdown_and_json(capsys):
    import json

    from lerobot_embodisteer.cli import parse
    from lerobot_embodisteer.eval.bench import main

    command, cfg = parse(["bench", "--preset=tiny", "--repeats=1", "--robots=panda"])
    assert command == "bench"
    summary = main(cfg)
    out = capsys.readouterr().out.strip().splitlines()
    assert json.loads(out[-1]) == summary
    assert {"device", "base_ms", "steering_ms", "ratio"} <= set(summary) and summary["base_ms"] > 0
    assert any(line.startswith("| clearance query |") for line in out)
