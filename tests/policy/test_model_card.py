"""The model card says how the checkpoint behaves: its benchmark rows, steering settings, validated arms, limits."""

from __future__ import annotations

import shutil

from lerobot_embodisteer.eval.demo import embedded_checkpoint
from lerobot_embodisteer.policy.model_card import EVALUATION_FILE, attach_evaluation
from lerobot_embodisteer.policy.modeling_embodisteer import EmbodiSteerPolicy

ROWS = [
    {"task": "place", "robot": "ur5", "method": "ee", "obstacles": "protocol", "n_episodes": 20, "tsr": 70.0, "cor": 30.0},
    {"task": "place", "robot": "ur5", "method": "embodisteer", "obstacles": "protocol", "n_episodes": 20, "tsr": 60.0,
     "cor": 0.0},
]  # fmt: skip


def test_card_renders_evaluation_and_limits_from_a_checkpoint(tmp_path):
    ckpt = tmp_path / "ckpt"
    shutil.copytree(embedded_checkpoint(), ckpt)
    attach_evaluation(
        ckpt, ROWS, "paper", "embodisteer eval --robots=ur5", {"processor": "x86_64", "torch": "2.14"}
    )
    card = (ckpt / "README.md").read_text()
    assert "## Evaluation" in card and "| place | ur5 | embodisteer | protocol | 20 | 60.0 | 0.0 |" in card
    assert "`paper` benchmark protocol" in card and "**Arms validated on the benchmark:** ur5" in card
    assert "## Safety and limits" in card and "does **not** guarantee collision-free motion" in card
    # Saving a loaded checkpoint (push_to_hub saves the same way) carries the evaluation and the card along.
    policy = EmbodiSteerPolicy.from_pretrained(ckpt)
    policy.config.pretrained_path = ckpt
    policy.save_pretrained(tmp_path / "copy")
    assert (tmp_path / "copy" / EVALUATION_FILE).is_file()
    assert (
        "| place | ur5 | ee | protocol | 20 | 70.0 | 30.0 |" in (tmp_path / "copy" / "README.md").read_text()
    )


def test_card_without_evaluation_says_how_to_get_one(tmp_path):
    policy = EmbodiSteerPolicy.from_pretrained(embedded_checkpoint())
    card = policy.model_card()
    assert "Not evaluated yet" in card and "--card=true" in card and "## Safety and limits" in card
