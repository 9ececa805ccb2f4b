"""The scripted expert through the episode loop: its acceptance summary."""

from __future__ import annotations


def test_replay_summary_reports_rates():
    from lerobot_embodisteer.eval.expert import replay_summary

    s = replay_summary("floating", "lever", "random", range(2))
    assert s["n_episodes"] == 2 and s["tsr"] == 100.0 and s["cor"] == 0.0 and s["rwd"] == 1.0
    assert [e["seed"] for e in s["episodes"]] == [0, 1]
