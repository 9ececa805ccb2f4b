"""Refactors must not move a benchmark number: a seeded slice of the benchmark and of `embodisteer demo`, run with
the embedded checkpoint, must reproduce the recorded episodes exactly (success, contact, length, clearance).

The references (`tests/fixtures/regeneration_slice*.json`, one per CPU model and vector instruction set) were
written by this test with REGENERATE=1 (the first when the fused joint-space step landed, the Intel one from the
commit before the paper protocol, the AVX-512 AMD one from the commit before the wrist camera's field of view
entered the observation); regenerate only for a change that is meant to alter results, and say so. Episodes are
bitwise reproducible on one CPU model and instruction set only (float rounding of the BLAS kernels differs between
CPUs, and MKL's AVX2 and AVX-512 kernels differ on one "AMD EPYC" model name; a rollout amplifies it), so each
fixture records the CPU and torch's CPU capability it was written with; on a machine without one the test is
skipped with that reason (regenerate there from the commit before your change, then compare). A fixture without
a recorded capability matches any. The slice runs under the `legacy` protocol, the rules it was recorded under.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

FIXTURES = Path(__file__).parent.parent / "fixtures"


def _fixture_for(cpu: str, capability: str) -> Path:
    """The fixture recorded on this CPU model and capability (a new file name when there is none yet)."""
    for path in sorted(FIXTURES.glob("regeneration_slice*.json")):
        recorded = json.loads(path.read_text())
        if recorded.get("cpu") == cpu and recorded.get("cpu_capability", capability) == capability:
            return path
    slug = "".join(c if c.isalnum() else "_" for c in f"{cpu} {capability}".lower()).strip("_")
    return FIXTURES / f"regeneration_slice_{slug}.json"


def _cpu() -> str:
    """The CPU model name (the first `model name` of /proc/cpuinfo), or the platform's processor string."""
    import platform

    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _episode_key(e: dict) -> tuple:
    return (e["robot"], e["method"], e["seed"])


def _outcome(e: dict) -> dict:
    clearance = e.get("min_clearance")
    return {
        "success": e["success"],
        "collision": e["collision"],
        "steps": e["steps"],
        "protective_stop": e.get("protective_stop"),
        "min_clearance": None if clearance is None else round(clearance, 6),
    }


@pytest.mark.slow  # ~1 min: `pytest -m slow` (.ci/run runs both sets)
def test_benchmark_and_demo_slices_regenerate_identically(tmp_path):
    import torch

    from lerobot_embodisteer.eval.demo import embedded_checkpoint, run_demo
    from lerobot_embodisteer.eval.runner import evaluate

    assert torch.get_num_threads() == 1  # actions are bitwise reproducible at a fixed thread count only
    ckpt = embedded_checkpoint()
    # The legacy protocol (the rules these episodes were recorded under) must still reproduce them exactly.
    evaluate(
        ckpt,
        tmp_path / "bench",
        ["place"],
        ["ur5", "panda"],
        ["ee", "joint", "embodisteer"],
        ["random"],
        n_episodes=2,
        seed=0,
        batch_size=2,
        progress=False,
        protocol="legacy",
    )
    episodes = [json.loads(line) for line in (tmp_path / "bench" / "episodes.jsonl").read_text().splitlines()]
    demo = run_demo(
        tmp_path / "demo",
        ["ur5"],
        obstacles="random",
        episodes=2,
        seed=0,
        record=False,
        progress=False,
        protocol="legacy",
        side_by_side=False,
    )
    got = {
        "benchmark": {"|".join(map(str, _episode_key(e))): _outcome(e) for e in episodes},
        "demo": {k: demo[k] for k in ("robots", "ee", "embodisteer")},
        "cpu": _cpu(),
        # The vector kernels torch (and MKL with it) dispatch to: AVX2 and AVX-512 round differently.
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
    }
    fixture = _fixture_for(got["cpu"], got["cpu_capability"])
    if os.environ.get("REGENERATE") == "1":
        fixture.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
    if not fixture.is_file():
        recorded = [
            (r.get("cpu"), r.get("cpu_capability", "any"))
            for r in (json.loads(p.read_text()) for p in sorted(FIXTURES.glob("regeneration_slice*.json")))
        ]
        pytest.skip(
            f"the fixtures were recorded on {recorded}, this is {(got['cpu'], got['cpu_capability'])!r}"
        )
    want = json.loads(fixture.read_text())
    assert got["benchmark"] == want["benchmark"]
    assert got["demo"] == want["demo"]
