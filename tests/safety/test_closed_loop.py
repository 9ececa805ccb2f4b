"""Closed loop, not kernels: EmbodiSteer rolled out on every arm on layouts an oracle can execute without contact
must make no contact and keep the executed motion's collision spheres clear of the cuboids.

The seed sets are the oracle-avoidable seeds recorded by `scripts/closed_loop_safety.py` in
results/safety/closed_loop/closed_loop.json (the oracle never sees the policy); this test reruns the first two of
every arm through the same script.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SEEDS = ROOT / "results" / "safety" / "closed_loop" / "closed_loop.json"


@pytest.mark.slow  # ~6 min: 9 arms x 2 episodes of up to 250 steps
def test_embodisteer_makes_no_contact_on_avoidable_layouts_on_every_arm(tmp_path):
    out = tmp_path / "safety"
    subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "closed_loop_safety.py"), f"--seeds_from={SEEDS}", "--per_arm=2",
         f"--out={out}"],
        check=True, cwd=ROOT, env={**os.environ, "HF_HUB_OFFLINE": "1"},
    )  # fmt: skip
    rows = json.loads((out / "closed_loop.json").read_text())["rows"]
    assert len(rows) == 9
    for row in rows:
        assert row["episodes"] > 0, f"{row['robot']}: no avoidable seed recorded"
        assert row["contacts"] == 0, f"{row['robot']}: contact on avoidable seeds {row['contact_seeds']}"
        assert row["min_clearance_executed_m"] >= 0.0, row
