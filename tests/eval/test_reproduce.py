"""`embodisteer reproduce` end to end at tiny sizes: real demos, real lerobot-train, evaluation, reports, resume."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lerobot_embodisteer.eval.reproduce import ReproduceConfig, reproduce, resolved
from lerobot_embodisteer.sim.seeds import EVAL_SEED


def _cfg(out: Path, **kw) -> ReproduceConfig:
    base = dict(
        out=out,
        tasks=["place"],
        robots=["ur5"],
        methods=["ee", "embodisteer"],
        obstacles=["none", "random"],
        episodes=1,
        demos=3,
        preset="tiny",
        steps=4,
        batch_size=4,
        ablations=["gamma=0,1"],
        progress=False,
        overrides=["--n_action_steps=16"],
    )
    base.update(kw)
    return ReproduceConfig(**base)


@pytest.mark.slow  # a full CLI pipeline: `pytest -m slow` (.ci/run runs both sets)
def test_reproduce_pipeline_and_resume(tmp_path):
    out = tmp_path / "run"
    res = reproduce(_cfg(out))
    ckpt = out / "train" / "place" / "checkpoints" / "last" / "pretrained_model"
    assert (ckpt / "model.safetensors").is_file() and (
        out / "data" / "place" / "meta" / "info.json"
    ).is_file()
    saved = json.loads((out / "results.json").read_text())
    assert saved["rows"] == res["rows"]
    # the base policy on its training embodiment first; without obstacles only ee and joint run on arms
    # (embodisteer == joint there); with obstacles every method
    assert [(r["robot"], r["method"], r["obstacles"]) for r in res["rows"]] == [
        ("floating", "none", "none"),
        ("ur5", "ee", "none"),
        ("ur5", "ee", "random"),
        ("ur5", "embodisteer", "random"),
    ]
    for r in res["rows"]:
        assert r["n_episodes"] == 1 and {"task", "robot", "tsr", "rwd", "cor"} <= set(r)
    assert [(a["ablation"], a["value"]) for a in res["ablations"]] == [("gamma", "0"), ("gamma", "1")]
    meta = res["meta"]
    # evaluated on held-out layouts: the demos were seeds 0-2, the episodes start at EVAL_SEED
    assert (
        meta["seeds"] == [EVAL_SEED, EVAL_SEED]
        and meta["machine"]["cpu_count"] >= 1
        and meta["config"]["steps"] == 4
    )
    md = (out / "results.md").read_text()
    for needle in ("Table 1", "Table 3", "## Targets", "## Ablations", "plots/per_arm_random.png"):
        assert needle in md
    assert (out / "plots" / "per_arm_random.png").stat().st_size > 1000
    embedded = out / "embedded" / "place"
    assert (
        res["meta"]["embedded"] == str(embedded) and "## Provenance" in (embedded / "README.md").read_text()
    )
    embedded = out / "embedded" / "place"
    assert (
        res["meta"]["embedded"] == str(embedded) and "## Provenance" in (embedded / "README.md").read_text()
    )
    log = (out / "train" / "place.log").read_text()
    assert "End of training" in log  # it really was lerobot-train

    # Resume: every stage is found and skipped (nothing retrained or re-evaluated), reports are rewritten.
    stamp = (ckpt / "model.safetensors").stat().st_mtime_ns
    unit = out / "eval" / "place" / "ur5" / "summary.json"
    unit_stamp = unit.stat().st_mtime_ns
    res2 = reproduce(_cfg(out))
    assert (ckpt / "model.safetensors").stat().st_mtime_ns == stamp and unit.stat().st_mtime_ns == unit_stamp
    assert res2["rows"] == res["rows"]

    # A changed setting is not silently reused: two episodes per row re-run the evaluation, training is kept.
    res3 = reproduce(_cfg(out, episodes=2, ablations=[]))
    assert {r["n_episodes"] for r in res3["rows"]} == {2} and res3["meta"]["seeds"] == [
        EVAL_SEED,
        EVAL_SEED + 1,
    ]
    assert (ckpt / "model.safetensors").stat().st_mtime_ns == stamp


def test_config_errors_name_the_field(tmp_path):
    with pytest.raises(ValueError, match="tasks"):
        resolved(_cfg(tmp_path, tasks=["toast"]))
    with pytest.raises(ValueError, match="robots"):
        resolved(_cfg(tmp_path, robots=["r2d2"]))
    with pytest.raises(ValueError, match="methods"):
        resolved(_cfg(tmp_path, methods=["ee", "magic"]))
    with pytest.raises(ValueError, match="episodes"):
        resolved(_cfg(tmp_path, episodes=0))
    with pytest.raises(ValueError, match="ablation"):
        resolved(_cfg(tmp_path, ablations=["beta"]))
    with pytest.raises(ValueError, match="checkpoints"):
        resolved(_cfg(tmp_path, checkpoints={"mug": "x"}))
    # evaluation seeds that are demo layouts (demos 0-2 here), also through the ablations' episode count
    with pytest.raises(ValueError, match=r"eval_seed.*seeds 2-2 are training layouts"):
        resolved(_cfg(tmp_path, eval_seed=2))
    with pytest.raises(ValueError, match="eval_seed"):
        resolved(_cfg(tmp_path, seed=5, eval_seed=0, ablation_episodes=6))
    resolved(_cfg(tmp_path, seed=5, eval_seed=0, episodes=5))  # 0-4 vs demos 5-7: disjoint
    (tmp_path / "a_file").write_text("x")
    with pytest.raises(ValueError, match=r"out='.*a_file' is a file; give a folder"):
        resolved(_cfg(tmp_path / "a_file"))
