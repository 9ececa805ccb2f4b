"""The Ray backend: a real two-worker local Ray cluster gives the local backend's rows, and resumes."""

from __future__ import annotations

import json
import os

import pytest

from lerobot_embodisteer.cli_configs import RayArgs
from lerobot_embodisteer.eval.demo import embedded_checkpoint
from lerobot_embodisteer.eval.reproduce import ReproduceConfig, reproduce, resolved


def _cfg(out, backend: str) -> ReproduceConfig:
    return ReproduceConfig(
        out=out,
        tasks=["place"],
        robots=["ur5", "panda"],
        methods=["ee"],
        obstacles=["none"],
        protocol="legacy",
        episodes=1,
        eval_batch=1,
        checkpoints={"place": str(embedded_checkpoint())},
        floating=False,
        embed_task=None,
        progress=False,
        backend=backend,
        ray=RayArgs(workers=2),
    )


def _rows(res: dict) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in res["rows"]]


@pytest.mark.slow  # starts a local Ray instance with two worker actors (~1 min)
@pytest.mark.ray
def test_ray_rows_equal_local_rows_and_resume(tmp_path):
    pytest.importorskip("ray", reason="the Ray backend needs the `ray` extra: pip install '.[ray]'")
    local = reproduce(_cfg(tmp_path / "local", "local"))
    ray_res = reproduce(_cfg(tmp_path / "ray", "ray"))
    assert _rows(ray_res) == _rows(local) and len(local["rows"]) == 2
    assert ray_res["meta"]["backend"] == {"backend": "ray", "ray_address": "local", "workers": 2}
    assert ray_res["meta"]["machine"]["torch_threads"] == 1
    units = sorted((tmp_path / "ray" / "eval" / "place").iterdir())
    assert [json.loads((u / "worker.json").read_text())["backend"] for u in units] == ["ray", "ray"]
    # Interrupted after one unit: the finished one is not run again, the other is, with the same rows.
    done, lost = units
    os.remove(lost / "summary.json")
    before = (done / "summary.json").stat().st_mtime_ns
    again = reproduce(_cfg(tmp_path / "ray", "ray"))
    assert (done / "summary.json").stat().st_mtime_ns == before
    assert _rows(again) == _rows(local)


def test_ray_backend_names_its_extra_when_missing(monkeypatch):
    import builtins

    from lerobot_embodisteer.eval import ray_backend

    real = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray":
            raise ImportError("No module named 'ray'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(RuntimeError, match=r"pip install '.*\[ray\]'"):
        ray_backend.require_ray()


def test_backend_is_checked():
    with pytest.raises(ValueError, match="backend='slurm' is not one of"):
        resolved(_cfg("/tmp/x", "slurm"))


@pytest.mark.slow  # a local Ray instance behind `embodisteer eval --backend=ray`
@pytest.mark.ray
def test_eval_cli_on_ray_matches_local(tmp_path, capsys):
    pytest.importorskip("ray", reason="the Ray backend needs the `ray` extra: pip install '.[ray]'")
    from lerobot_embodisteer.cli import main

    args = [
        f"--policy.path={embedded_checkpoint()}",
        "--tasks=place",
        "--robots=ur5",
        "--methods=ee",
        "--obstacles=none",
        "--protocol=legacy",
        "--episodes=1",
    ]
    assert main(["eval", *args, f"--out={tmp_path / 'local'}"]) == 0
    local = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert main(["eval", *args, f"--out={tmp_path / 'ray'}", "--backend=ray", "--ray.workers=1"]) == 0
    ray_rows = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa: E731
    assert strip(ray_rows) == strip(local)
    assert main(["eval", *args, f"--out={tmp_path / 'x'}", "--backend=ray", "--videos=1"]) == 2
