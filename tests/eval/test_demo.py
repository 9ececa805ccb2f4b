"""`embodisteer demo`: the embedded checkpoint ships with the package; the demo prints the documented JSON."""

from __future__ import annotations

import json

import pytest
from cli_utils import run_cli

from lerobot_embodisteer.eval.demo import embedded_checkpoint


def test_embedded_checkpoint_is_a_lerobot_checkpoint():
    from lerobot.configs.policies import PreTrainedConfig

    import lerobot_embodisteer.policy  # noqa: F401  (registers the `embodisteer` config type, as the plugin does)

    path = embedded_checkpoint()
    cfg = PreTrainedConfig.from_pretrained(path)
    assert cfg.type == "embodisteer" and (path / "README.md").is_file()
    assert (path / "model.safetensors").stat().st_size < 12_000_000  # "a few MB" in the repository
    with pytest.raises(FileNotFoundError, match="embedded"):
        embedded_checkpoint("toast")


@pytest.mark.slow  # a full CLI pipeline: `pytest -m slow` (.ci/run runs both sets)
def test_demo_cli_last_line_is_json(tmp_path):
    proc = run_cli(
        "lerobot_embodisteer.cli",
        ["demo", "--robots=ur5", "--episodes=1", f"--out={tmp_path / 'd'}"],
        cwd=tmp_path,
    )
    last = json.loads(proc.stdout.strip().splitlines()[-1])
    assert set(last) == {"robots", "ee", "embodisteer"} and last["robots"] == ["ur5"]
    assert set(last["ee"]) == {"tsr", "cor"} and set(last["embodisteer"]) == {"tsr", "cor"}
    assert "| task | robot | method |" in proc.stdout
    res = json.loads((tmp_path / "d" / "demo.json").read_text())
    assert res["robots"] == ["ur5"] and len(res["videos"]) == 2 and res["rrd"].endswith(".rrd")
    # One EE | EmbodiSteer video per arm, two labelled 640 x 480 views side by side, with its GIF and still.
    from PIL import Image

    (pair,) = res["side_by_side"]
    assert set(pair) >= {"mp4", "png", "gif", "ee", "embodisteer"}
    assert Image.open(pair["png"]).size == (2 * 640 + 8, 480)
