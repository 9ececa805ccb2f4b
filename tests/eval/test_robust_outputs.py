"""Bad arguments stop before any work with one line; result files survive kills; interrupted units resume."""

from __future__ import annotations

import json
import logging
import subprocess
import sys

import pytest
import torch

from lerobot_embodisteer.cli import main as embodisteer
from lerobot_embodisteer.eval.atomic_files import read_json, write_json_atomic
from lerobot_embodisteer.eval.demo import embedded_checkpoint
from lerobot_embodisteer.eval.eval_units import EvalUnit, run_units
from lerobot_embodisteer.eval.results_files import machine_info
from lerobot_embodisteer.eval.runner import evaluate

CKPT = str(embedded_checkpoint("place"))


def _cli(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "lerobot_embodisteer.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
        env={"HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin"},
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--episodes=-3"], "--episodes must be a positive integer"),
        (["--episodes=0"], "--episodes must be a positive integer"),
        (["--tasks=nope"], "unknown task(s) ['nope']; choose from"),
        (["--methods=fly"], "unknown method(s) ['fly']; choose from"),
        (["--obstacles=weird"], "unknown obstacles 'weird'"),
        (["--robots=floating", "--methods=ee"], "nothing to evaluate"),
        (["--robots=nosuchbot"], "unknown robot 'nosuchbot'"),
        (["--policy.path=/no/such/ckpt"], "no such checkpoint folder"),
    ],
)
def test_eval_arguments_are_checked_before_any_work(tmp_path, capsys, args, message):
    argv = ["eval", f"--policy.path={CKPT}", f"--out={tmp_path / 'out'}", *args]
    assert embodisteer(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("embodisteer: error:") and message in err, err
    assert not (tmp_path / "out").exists()  # nothing was started


@pytest.mark.slow  # a full CLI pipeline: `pytest -m slow` (.ci/run runs both sets)
def test_the_console_command_exits_2_with_one_line(tmp_path):
    proc = _cli("eval", f"--policy.path={CKPT}", "--episodes=-3", f"--out={tmp_path / 'out'}")
    assert (
        proc.returncode == 2
        and proc.stderr.strip() == "embodisteer: error: --episodes must be a positive integer, got -3"
    )


@pytest.mark.slow  # CLI processes
def test_yaml_errors_name_the_file_and_line_and_paths_are_paths(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: arm\njoints: [a, b\nbase_link: : x\n")
    proc = _cli("check-robot", f"--robots={bad}")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert f"{bad}: line 3" in proc.stderr and "invalid YAML" in proc.stderr
    proc = _cli("check-robot", "--robots=../../configs/robots/ur5", cwd=tmp_path)
    assert proc.returncode == 2 and "robot file not found: ../../configs/robots/ur5" in proc.stderr


def test_atomic_json_and_corrupt_markers_are_named(tmp_path, caplog):
    path = tmp_path / "a" / "x.json"
    write_json_atomic(path, {"ok": 1})
    assert read_json(path) == {"ok": 1} and [p.name for p in path.parent.iterdir()] == ["x.json"]
    path.write_text('{"ok": 1, "trunc')  # what a kill during a plain write leaves
    with caplog.at_level(logging.WARNING):
        assert read_json(path) is None
    assert str(path) in caplog.text and "corrupt" in caplog.text
    assert machine_info("cpu")["torch_threads"] == torch.get_num_threads()


def _unit(out) -> EvalUnit:
    return EvalUnit(CKPT, str(out), "place", "ur5", ["joint"], ["none"], 4, 0, "cpu", [], batch_size=2)


@pytest.mark.slow  # a full CLI pipeline: `pytest -m slow` (.ci/run runs both sets)
def test_a_killed_unit_resumes_its_finished_batches_with_identical_results(tmp_path, caplog):
    ref = run_units([_unit(tmp_path / "ref")], 1, "ref", progress=False)
    unit = _unit(tmp_path / "cut")
    run_units([unit], 1, "cut", progress=False)
    episodes = tmp_path / "cut" / "none" / "episodes.jsonl"
    lines = episodes.read_text().splitlines()
    assert len(lines) == 4
    # A kill after the first lockstep batch and during the summary write:
    episodes.write_text("\n".join(lines[:2]) + "\n" + lines[2][:25])
    unit.summary_path.write_text('[{"task": "pla')
    calls = []
    import lerobot_embodisteer.eval.runner as runner_mod

    original = runner_mod.rollout_batch

    def counted(envs, runner, seeds, *a, **kw):
        calls.append(list(seeds))
        return original(envs, runner, seeds, *a, **kw)

    runner_mod.rollout_batch = counted
    try:
        with caplog.at_level(logging.WARNING):
            rows = run_units([unit], 1, "cut", progress=False)
    finally:
        runner_mod.rollout_batch = original
    assert "summary.json is corrupt" in caplog.text
    assert calls == [[2, 3]]  # only the missing batch ran again
    assert rows == ref
    kept = [json.loads(x) for x in episodes.read_text().splitlines()]
    want = [json.loads(x) for x in (tmp_path / "ref" / "none" / "episodes.jsonl").read_text().splitlines()]
    strip = lambda eps: [{k: v for k, v in e.items() if k != "wall_s"} for e in eps]  # noqa: E731
    assert strip(kept) == strip(want)
    # Other settings in the same folder: nothing is reused.
    other = EvalUnit(CKPT, str(tmp_path / "cut"), "place", "ur5", ["joint"], ["none"], 2, 5, "cpu", [], 2)
    assert not other.same_settings() and not other.is_done()


def test_evaluate_rejects_bad_arguments_as_a_library_call(tmp_path):
    with pytest.raises(ValueError, match="--episodes must be a positive integer"):
        evaluate(CKPT, tmp_path, ["place"], ["ur5"], ["ee"], ["none"], n_episodes=-1, progress=False)


def test_a_descriptor_path_labels_results_and_files_by_its_name(tmp_path):
    from lerobot_embodisteer.embodiment.registry import robot_yaml_path

    path = str(robot_yaml_path("ur5"))  # an absolute YAML path, as a user passes their own arm
    rows = evaluate(
        CKPT, tmp_path, ["place"], [path], ["joint"], ["none"], n_episodes=1, videos=1, progress=False
    )
    assert [r["robot"] for r in rows] == ["ur5"]
    assert [p.name for p in (tmp_path / "videos").iterdir()] == ["place_ur5_joint_none_0.mp4"]
