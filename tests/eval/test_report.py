"""Tables and target checks from hand-made summary rows (values chosen so every average is known)."""

from __future__ import annotations

import pytest

from lerobot_embodisteer.eval.report import (
    ablation_table,
    average,
    check_targets,
    main_table,
    ordered,
    per_arm_table,
    safe_success_table,
    wilson_interval,
)


def _row(task, robot, method, obstacles, tsr, cor, rwd=0.5, n=10):
    return dict(
        task=task, robot=robot, method=method, obstacles=obstacles, n_episodes=n, tsr=tsr, rwd=rwd, cor=cor
    )


@pytest.fixture
def rows() -> list[dict]:
    out = []
    for task in ("place", "lever"):
        for robot, k in (("ur5", 0), ("panda", 10)):
            out += [
                _row(task, robot, "ee", "none", 90 + k / 10, 0),
                _row(task, robot, "joint", "none", 88 + k / 10, 0),
                _row(task, robot, "ee", "random", 30 + k, 60),
                _row(task, robot, "ee_cbf", "random", 50, 20),
                _row(task, robot, "embodisteer", "random", 60 + k, 10 + k),
            ]
    return out


def test_average_and_order(rows):
    a = average(rows, method="embodisteer", obstacles="random")
    assert a["tsr"] == pytest.approx(65.0) and a["cor"] == pytest.approx(15.0) and a["n_episodes"] == 40
    assert average(rows, method="joint_cg") is None
    assert ordered(["b", "a", "c", "a"], ("c", "a")) == ["c", "a", "b"]


def test_main_table_layout(rows):
    table = main_table(rows).splitlines()
    assert table[0].startswith("| Obstacles | Method | place TSR | place RWD | place COR | lever TSR")
    assert table[0].endswith("Average TSR | Average RWD | Average COR | Paper TSR | Paper RWD | Paper COR |")
    body = {tuple(c.strip() for c in line.split("|")[1:3]): line for line in table[2:]}
    assert set(body) == {
        ("w/o obs.", "EE"),
        ("w/o obs.", "Joint"),
        ("w/ obs. (random)", "EE"),
        ("w/ obs. (random)", "EE w/ CBF"),
        ("w/ obs. (random)", "EmbodiSteer"),
    }
    cells = [c.strip() for c in body[("w/ obs. (random)", "EmbodiSteer")].split("|")[3:-1]]
    # best TSR, tied RWD and lowest COR in bold; the averages carry binomial 95 % intervals over the pooled episodes
    n = average(rows, obstacles="random", method="embodisteer")["n_episodes"]
    lo, hi = wilson_interval(65.0, n)
    assert cells[-6] == f"**65.0** [{lo:.0f}-{hi:.0f}]" and cells[-5] == "**.500**"
    assert cells[-4].startswith("**15.0** [")
    assert cells[-3:] == ["64.2", ".777", "11.5"]  # the paper's Table 1 average beside ours
    assert "--" in body[("w/o obs.", "EE")]  # no COR without obstacles
    # w/o-obstacle rows come first, then the obstacle block in method order
    assert list(body)[0] == ("w/o obs.", "EE") and list(body)[-1] == ("w/ obs. (random)", "EmbodiSteer")


def test_per_arm_table_cells(rows):
    text = per_arm_table(rows)
    assert "**place**" in text and "**lever**" in text
    line = next(ln for ln in text.splitlines() if "EmbodiSteer" in ln)
    assert "| 60 / 0.50 / 10 | 70 / 0.50 / 20 | 65 / 0.50 / 15 |" in line


def test_targets(rows):
    checks = {c["target"]: c for c in check_targets(rows)}
    cor = checks["COR reduction of embodisteer vs ee, relative (%)"]
    assert cor["measured"] == pytest.approx(100 * (60 - 15) / 60, abs=0.1) and cor["ok"]
    gain = checks["TSR gain of embodisteer over ee (points)"]
    assert gain["measured"] == pytest.approx(30.0) and gain["ok"]
    assert checks["embodisteer has the best average TSR with obstacles"]["ok"]
    gap = checks["without obstacles, joint TSR within 3 points of ee"]
    assert gap["measured"] == pytest.approx(-2.0) and gap["ok"]


def test_targets_report_misses(rows):
    worse = [dict(r, tsr=r["tsr"] - 40) if r["method"] == "embodisteer" else r for r in rows]
    checks = {c["target"]: c for c in check_targets(worse)}
    assert not checks["TSR gain of embodisteer over ee (points)"]["ok"]
    best = checks["embodisteer has the best average TSR with obstacles"]
    assert not best["ok"] and best["measured"].startswith("ee_cbf")


def test_ablation_table():
    rows = [
        dict(_row("place", r, "embodisteer", "random", t, c), ablation="gamma", value=v)
        for v, t, c in (("0.0", 40, 50), ("1.0", 60, 10))
        for r in ("ur5", "panda")
    ]
    lines = ablation_table(rows).splitlines()
    # Wilson intervals of 8 / 20 and 10 / 20 (scipy's binomtest(...).proportion_ci(method="wilson") agrees)
    assert (
        lines[2] == "| gamma | 0.0 | EmbodiSteer | 40.0 [22-61] | 0.500 | 50.0 [30-70] |  | 20 |"
    )  # no ssr here
    assert lines[3] == "| gamma | 1.0 | EmbodiSteer | 60.0 [39-78] | 0.500 | 10.0 [3-30] |  | 20 |"


def test_significance_table_pools_arms_and_tests_against_ee(rows):
    from scipy.stats import fisher_exact

    from lerobot_embodisteer.eval.report import fisher_p, significance_table

    # fisher_p works on the counts behind the rates: 12 / 20 vs 4 / 20.
    assert fisher_p(60.0, 20, 20.0, 20) == pytest.approx(fisher_exact([[12, 8], [4, 16]])[1])
    lines = significance_table(rows).splitlines()
    assert lines[0].startswith("| Obstacles | Method | episodes | TSR [95 % CI] | TSR vs EE |")
    by = {tuple(c.strip() for c in line.split("|")[1:3]): line for line in lines[2:]}
    assert "(baseline)" in by[("random", "EE")] and "(baseline)" in by[("none", "EE")]
    # random, pooled over 2 tasks x 2 arms (40 episodes): EE TSR 35 % / COR 60 %, EmbodiSteer TSR 65 % / COR 15 %
    es = by[("random", "EmbodiSteer")]
    p_tsr, p_cor = fisher_p(65.0, 40, 35.0, 40), fisher_p(15.0, 40, 60.0, 40)
    assert f"+30.0, p = {p_tsr:.2g} *" in es and f"-45.0, p = {p_cor:.2g} *" in es and "| 40 |" in es
    # Joint vs EE without obstacles differs by 2 points: not significant, no star.
    joint = by[("none", "Joint")]
    assert "-2.0, p = 1" in joint and "*" not in joint


def test_safe_success_table():
    rows = [
        dict(_row("place", r, m, "random", 50, c), ssr=s)
        for r in ("ur5", "panda")
        for m, c, s in (("ee", 60, 10), ("embodisteer", 10, 45))
    ]
    lines = safe_success_table(rows).splitlines()
    assert lines[2] == "| random | EE | 50.0 | 60.0 | 10.0 |"
    assert lines[3] == "| random | EmbodiSteer | 50.0 | 10.0 | 45.0 |"


def test_wilson_interval_and_plot_colours(rows, tmp_path):
    from lerobot_embodisteer.eval.plots import plot_per_arm
    from lerobot_embodisteer.eval.report import METHOD_COLORS, METHOD_ORDER

    lo, hi = wilson_interval(50.0, 20)
    assert lo == pytest.approx(29.9, abs=0.1) and hi == pytest.approx(70.1, abs=0.1)  # Wilson, z = 1.96
    assert wilson_interval(0.0, 10)[0] == 0.0 and wilson_interval(100.0, 10)[1] == 100.0
    assert set(METHOD_ORDER) <= set(METHOD_COLORS) and len(set(METHOD_COLORS.values())) == len(METHOD_COLORS)
    png = plot_per_arm(rows, tmp_path / "p.png")
    assert png.stat().st_size > 5000


def _write(path, obj):
    import json

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj))


def test_checkpoint_recipe_reads_the_checkpoint_step_not_the_schedule(tmp_path):
    from lerobot_embodisteer.eval.results_files import checkpoint_recipe, recipe_text

    ckpt = tmp_path / "checkpoints" / "008000" / "pretrained_model_ema"
    train = {
        "steps": 12000,
        "batch_size": 64,
        "ema": {"type": "warmup"},
        "policy": {"optimizer_lr": 5e-4, "preset": "cpu"},
    }
    _write(ckpt / "train_config.json", train)
    _write(ckpt / "config.json", {"n_action_steps": 4, "input_features": {"observation.state": {}}})
    # Without the training state (an exported copy) the schedule length is all that is known.
    assert checkpoint_recipe(ckpt)["steps"] == 12000
    _write(ckpt.parent / "training_state" / "training_step.json", {"step": 8000})
    r = checkpoint_recipe(ckpt)
    assert (r["steps"], r["schedule_steps"], r["lr"], r["ema"], r["images"]) == (
        8000,
        12000,
        5e-4,
        True,
        False,
    )
    assert (
        "8000 lerobot-train steps of a 12000-step schedule (batch 64, lr 0.0005, EMA weights)"
        in recipe_text(r)
    )
    # The raw weights of the same run are not the EMA ones.
    raw = ckpt.parent / "pretrained_model"
    _write(raw / "train_config.json", train)
    assert checkpoint_recipe(raw)["ema"] is False and "EMA" not in recipe_text(checkpoint_recipe(raw))
    # The checkpoint at the end of its run reports one number.
    _write(ckpt.parent / "training_state" / "training_step.json", {"step": 12000})
    assert "schedule" not in recipe_text(checkpoint_recipe(ckpt))


def _merge_script():
    """scripts/merge_results.py as a module (the results bookkeeping only scripts use lives there)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "scripts" / "merge_results.py"
    spec = importlib.util.spec_from_file_location("merge_results", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _results(rows, tasks, created, **config):
    machine = {
        "processor": "x86_64",
        "cpu_count": 2,
        "torch": "2",
        "torch_threads": 1,
        "device": "cpu",
        "lerobot": "0.7.1",
        "mujoco": "4",
        "platform": "Linux",
        "python": "3.12",
    }
    cfg = {
        "tasks": tasks,
        "robots": ["ur5", "panda"],
        "methods": ["ee", "ee_cbf", "embodisteer"],
        "obstacles": ["none", "random"],
        "seed": 0,
        "floating": True,
        "preset": "cpu",
        **config,
    }
    meta = {
        "created": created,
        "machine": machine,
        "seeds": [0, 9],
        "episodes_per_row": 10,
        "config": cfg,
        "checkpoints": {t: f"ckpt/{t}" for t in tasks},
        "recipes": {t: {"steps": 8000} for t in tasks},
        "embedded": None,
        "wall_s": 60.0,
    }
    return {"meta": meta, "rows": [r for r in rows if r["task"] in tasks], "ablations": [], "targets": []}


def test_merged_results_keep_every_row_and_name_their_sources(rows, tmp_path):
    from lerobot_embodisteer.eval.results_files import write_reports

    merge_results = _merge_script().merge_results
    a, b = _results(rows, ["place"], "2026-12-16"), _results(rows, ["lever"], "2026-12-18")
    merged = merge_results([a, b], ["old/results.json", "new/results.json"])
    assert merged["rows"] == a["rows"] + b["rows"] and merged["meta"]["config"]["tasks"] == ["place", "lever"]
    assert merged["targets"] == check_targets(rows)
    assert merged["meta"]["checkpoints"] == {"place": "ckpt/place", "lever": "ckpt/lever"}
    write_reports(merged, tmp_path)
    md = (tmp_path / "results.md").read_text()
    assert (
        "- `old/results.json` (2026-12-16): place" in md and "- `new/results.json` (2026-12-18): lever" in md
    )
    # Rows that are not comparable, or the same task twice, are refused with the field that differs.
    with pytest.raises(ValueError, match=r"meta.config.robots"):
        merge_results([a, _results(rows, ["lever"], "x", robots=["ur5"])], ["a", "b"])
    with pytest.raises(ValueError, match=r"task 'place' is in both a and b"):
        merge_results([a, a], ["a", "b"])


def test_machine_info_records_the_threads_and_kernels_the_episodes_ran_with():
    import torch

    from lerobot_embodisteer.eval.results_files import _machine_line, machine_info

    info = machine_info("cpu")
    assert info["torch_cpu_capability"] == torch.backends.cpu.get_cpu_capability() != ""
    assert f"{info['torch_cpu_capability']} kernels" in _machine_line(info)
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        assert machine_info("cpu")["torch_threads"] == 2
        assert machine_info("cpu", jobs=2)["torch_threads"] == 1  # the worker processes set 1 thread each
    finally:
        torch.set_num_threads(before)


def test_some_tasks_of_a_run_merge_with_a_rerun_of_the_others(rows, tmp_path):
    """The rows of an unchanged policy (lever) from an earlier run, next to a rerun of the other tasks."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    select_tasks = _merge_script().select_tasks
    old, new = _results(rows, ["place", "lever"], "2026-12-16"), _results(rows, ["place"], "2026-12-18")
    old["meta"]["merged_over"] = "seeds"  # the earlier run may itself be two seed ranges pooled
    lever = select_tasks(old, ["lever"], "old")
    assert {r["task"] for r in lever["rows"]} == {"lever"} and lever["meta"]["checkpoints"] == {
        "lever": "ckpt/lever"
    }
    with pytest.raises(
        ValueError, match=r"old: tasks \['mug'\] are not among its tasks \['place', 'lever'\]"
    ):
        select_tasks(old, ["mug"], "old")
    _write(tmp_path / "old.json", old)
    _write(tmp_path / "new.json", new)
    script = Path(__file__).resolve().parents[2] / "scripts" / "merge_results.py"
    cmd = [sys.executable, str(script), f"{tmp_path / 'old.json'}#lever", str(tmp_path / "new.json"), "--out"]
    subprocess.run([*cmd, str(tmp_path / "merged")], check=True, capture_output=True)
    merged = json.loads((tmp_path / "merged" / "results.json").read_text())
    assert sorted(merged["meta"]["config"]["tasks"]) == ["lever", "place"]
    assert sorted(map(json.dumps, merged["rows"])) == sorted(map(json.dumps, [*lever["rows"], *new["rows"]]))
    # Without the selection the place rows would be there twice: refused with the reason.
    bad = subprocess.run(
        [
            sys.executable,
            str(script),
            str(tmp_path / "old.json"),
            str(tmp_path / "new.json"),
            "--out",
            str(tmp_path / "x"),
        ],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and "task 'place' is in both" in bad.stderr


def _episodes(seeds, robot, method, mult):
    """Episode dicts as a rollout writes them, success / contact a deterministic function of the seed."""
    return [
        {
            "task": "place",
            "robot": robot,
            "method": method,
            "obstacles": "random",
            "seed": s,
            "success": s * mult % 3 != 0,
            "max_reward": (s % 7) / 7,
            "collision": s * mult % 4 == 0,
            "protective_stop": s % 5 == 0,
        }
        for s in seeds
    ]


def test_seed_ranges_pool_to_the_rows_of_all_their_episodes(tmp_path):
    from lerobot_embodisteer.eval.metrics import summarize
    from lerobot_embodisteer.eval.results_files import write_reports

    merge_seed_ranges = _merge_script().merge_seed_ranges

    def run(seeds, n):
        eps = [
            e
            for robot in ("ur5", "panda")
            for m in ("ee", "embodisteer")
            for e in _episodes(seeds, robot, m, 2 if m == "ee" else 1)
        ]
        res = _results(summarize(eps), ["place"], f"run{seeds[0]}")
        res["meta"]["seeds"], res["meta"]["episodes_per_row"] = [seeds[0], seeds[-1]], n
        return res, eps

    (a, ea), (b, eb) = run(range(10000, 10010), 10), run(range(10010, 10023), 13)
    merged = merge_seed_ranges([b, a], ["b", "a"])  # any order: sorted by first seed
    want = summarize(ea + eb)
    assert [r["n_episodes"] for r in merged["rows"]] == [23] * 4
    for got, exp in zip(merged["rows"], want, strict=True):
        assert got.keys() == exp.keys()
        assert all(got[k] == pytest.approx(exp[k]) for k in exp)
    assert merged["meta"]["seeds"] == [10000, 10022] and merged["meta"]["episodes_per_row"] == 23
    assert merged["targets"] == check_targets(merged["rows"])
    write_reports(merged, tmp_path)
    md = (tmp_path / "results.md").read_text()
    assert "- `a` (run10000): seeds 10000..10009" in md and "Seeds 10000..10022 (23 episodes" in md
    # Overlapping or gapped seed ranges, other checkpoints, or other rows are refused, naming what differs.
    with pytest.raises(ValueError, match=r"a ends at seed 10009, a starts at 10000 \(they overlap\)"):
        merge_seed_ranges([a, a], ["a", "a"])
    c, _ = run(range(10011, 10020), 9)
    with pytest.raises(ValueError, match=r"leave a gap"):
        merge_seed_ranges([a, c], ["a", "c"])
    b["meta"]["checkpoints"] = {"place": "other"}
    with pytest.raises(ValueError, match=r"b: meta.checkpoints is \{'place': 'other'\}"):
        merge_seed_ranges([a, b], ["a", "b"])
    b["meta"]["checkpoints"] = a["meta"]["checkpoints"]
    b["rows"] = b["rows"][:-1]
    with pytest.raises(
        ValueError, match=r"do not have the same rows \(e.g. \{'task': 'place', 'robot': 'panda'"
    ):
        merge_seed_ranges([a, b], ["a", "b"])
