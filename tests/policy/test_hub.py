"""Push a policy to the Hub and pull it back with the real `huggingface_hub` client, against a fake Hub on loopback.

Nothing of `huggingface_hub` is mocked: `push_to_hub` (LeRobot's `HubMixin`: `create_repo` + `upload_folder`) and
`from_pretrained` (`hf_hub_download`) run in subprocesses whose HF_ENDPOINT points at `tests/fake_hub.py`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
import torch
from fake_hub import FakeHub
from lerobot.configs.types import FeatureType, PolicyFeature
from safetensors.torch import load_file

import lerobot_embodisteer
from lerobot_embodisteer.policy import EmbodiSteerConfig, EmbodiSteerPolicy

REPO_ID = "user/embodisteer-panda"
TOKEN = "dummy"
PACKAGE_ROOT = Path(lerobot_embodisteer.__file__).resolve().parents[1]

PUSH_SCRIPT = """
import json, sys
from pathlib import Path
from lerobot_embodisteer.policy import EmbodiSteerPolicy

src, repo_id = sys.argv[1], sys.argv[2]
policy = EmbodiSteerPolicy.from_pretrained(src)
policy.config.pretrained_path = Path(src)  # what `--policy.path=...` sets in lerobot-train / lerobot-eval
first = policy.push_to_hub(repo_id)
again = policy.push_to_hub(repo_id)  # nothing changed: the client must not make a second commit
print(json.dumps({"first": [str(first), first.oid], "again": [str(again), again.oid]}))
"""

PULL_SCRIPT = """
import dataclasses, hashlib, json, sys
from pathlib import Path
from huggingface_hub import HfApi, hf_hub_download
from lerobot.configs.policies import PreTrainedConfig
from safetensors.torch import save_file
from lerobot_embodisteer.policy import EmbodiSteerPolicy

repo_id, out = sys.argv[1], Path(sys.argv[2])
config = PreTrainedConfig.from_pretrained(repo_id)
policy = EmbodiSteerPolicy.from_pretrained(repo_id)
save_file({k: v.detach().contiguous().clone() for k, v in policy.state_dict().items()}, out / "pulled.safetensors")
weights = hf_hub_download(repo_id, "model.safetensors")  # cached by from_pretrained: only a HEAD
card = hf_hub_download(repo_id, "README.md")
try:
    PreTrainedConfig.from_pretrained("user/no-such-repo")
    missing = None
except Exception as err:
    missing = type(err).__name__
print(json.dumps({
    "config_type": type(config).__name__,
    "config_steering": dataclasses.asdict(config.steering),
    "policy_steering": dataclasses.asdict(policy.config.steering),
    "pretrained_path": str(policy.config.pretrained_path),
    "weights_path": weights,
    "weights_sha256": hashlib.sha256(Path(weights).read_bytes()).hexdigest(),
    "card": Path(card).read_text(),
    "files": sorted(HfApi().list_repo_files(repo_id)),
    "missing_repo_error": missing,
}))
"""


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _tiny_policy() -> EmbodiSteerPolicy:
    """A tiny-preset policy with seeded random weights and set normalisation ranges, deployed as embodisteer/panda."""
    torch.manual_seed(0)
    cfg = EmbodiSteerConfig(
        preset="tiny",
        device="cpu",
        input_features={
            "observation.state": PolicyFeature(FeatureType.STATE, (7,)),
            "observation.environment_state": PolicyFeature(FeatureType.ENV, (10,)),
        },
        output_features={"action": PolicyFeature(FeatureType.ACTION, (7,))},
    )
    # Only the strings travel: the arm need not be loadable (no set_embodiment).
    cfg.steering.method = "embodisteer"
    cfg.steering.robot = "panda"
    cfg.steering.gamma = 0.5
    policy = EmbodiSteerPolicy(cfg).eval()
    policy.action_codec.set_stats([-0.2] * 3, [0.2] * 3, [0.0], [0.085])
    policy.state_codec.set_stats(
        {
            "obs_pos_min": [-0.02] * 3,
            "obs_pos_max": [0.02] * 3,
            "abs_pos_min": [0.2, -0.4, 0.0],
            "abs_pos_max": [0.8, 0.4, 0.6],
            "grip_min": [0.0],
            "grip_max": [0.085],
        }
    )
    return policy


def _hub_env(endpoint: str, home: Path) -> dict[str, str]:
    """The environment of a client process talking only to the fake Hub."""
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("HF_", "HUGGINGFACE_"))
        and k.lower() not in ("http_proxy", "https_proxy", "all_proxy")
    }
    env.update(
        HF_ENDPOINT=endpoint,
        HF_TOKEN=TOKEN,
        HF_HUB_OFFLINE="0",
        HF_HUB_DISABLE_TELEMETRY="1",
        HF_HUB_DISABLE_PROGRESS_BARS="1",
        HF_HUB_ETAG_TIMEOUT="20",
        HF_HUB_DOWNLOAD_TIMEOUT="20",
        HF_HOME=str(home),
        NO_PROXY="127.0.0.1,localhost",
        no_proxy="127.0.0.1,localhost",
        TOKENIZERS_PARALLELISM="false",
        OMP_NUM_THREADS="1",
        # The client imports the same lerobot_embodisteer as this process, installed or not.
        PYTHONPATH=os.pathsep.join(filter(None, [str(PACKAGE_ROOT), os.environ.get("PYTHONPATH")])),
    )
    return env


def _run_client(hub: FakeHub, script: str, args: list[str], home: Path, cwd: Path) -> dict:
    """Run a client script in a fresh interpreter (HF_ENDPOINT is read at import); its last stdout line is JSON."""
    home.mkdir(parents=True, exist_ok=True)
    try:
        proc = subprocess.run(
            [sys.executable, "-c", script, *args],
            cwd=cwd,
            env=_hub_env(hub.endpoint, home),
            capture_output=True,
            text=True,
            timeout=120,
        )
    except subprocess.TimeoutExpired as err:
        raise AssertionError(f"client script timed out:\n{err.stderr}\n{hub.log_text()}") from err
    if proc.returncode != 0:
        raise AssertionError(
            f"client script failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}\n"
            f"{hub.log_text()}"
        )
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def pushed(tmp_path_factory):
    """A fake Hub holding REPO_ID, pushed (twice) by `EmbodiSteerPolicy.push_to_hub` in a client process."""
    tmp = tmp_path_factory.mktemp("hub")
    source = _tiny_policy()
    src_dir = tmp / "source_policy"
    source.save_pretrained(src_dir)
    with FakeHub(tmp / "server", token=TOKEN, max_requests=200, lifetime_s=240) as hub:
        result = _run_client(hub, PUSH_SCRIPT, [str(src_dir), REPO_ID], tmp / "push_home", cwd=tmp)
        yield SimpleNamespace(hub=hub, source=source, src_dir=src_dir, result=result, tmp=tmp)


@pytest.mark.slow  # client processes against a local Hub server (~30 s with the pull)
def test_push_to_hub_uploads_config_weights_and_model_card(pushed):
    hub, log = pushed.hub, pushed.hub.log_text()
    repo = hub.repo_dir(REPO_ID)
    files = sorted(p.name for p in repo.iterdir()) if repo.is_dir() else []
    for name in ("config.json", "model.safetensors", "README.md"):
        assert name in files, f"{name} missing from the pushed repo (has {files})\n{log}"

    card = (repo / "README.md").read_text()
    assert f"**Base checkpoint:** {pushed.src_dir}" in card, f"model card lacks the base checkpoint:\n{card}"
    assert "**Steering method:** `embodisteer`; **arm:** `panda`" in card, (
        f"model card lacks method/arm:\n{card}"
    )
    pushed_cfg = json.loads((repo / "config.json").read_text())
    assert pushed_cfg["type"] == "embodisteer", pushed_cfg
    assert pushed_cfg["steering"] == dataclasses.asdict(pushed.source.config.steering)
    assert load_file(repo / "model.safetensors").keys() == pushed.source.state_dict().keys()

    # The commit went through the Hub's API (validated card, preupload, NDJSON commit) with the token.
    for method, pattern in [
        ("POST", r"^/api/repos/create$"),
        ("POST", r"^/api/validate-yaml$"),
        ("POST", rf"^/api/models/{REPO_ID}/preupload/main"),
        ("POST", rf"^/api/models/{REPO_ID}/commit/main"),
    ]:
        assert hub.requests(method, pattern), f"the client never called {method} {pattern}\n{log}"
    assert not [e for e in hub.log if e["status"] >= 500], log

    # First push: one commit on top of the repo's initial one; second push: files unchanged, no commit.
    commits = hub.commits(REPO_ID)
    assert len(commits) == 2, f"expected initial + 1 upload commit, got {commits}\n{log}"
    assert commits[1]["summary"] == "Upload policy"
    first_url, first_oid = pushed.result["first"]
    assert first_oid == commits[1]["oid"] == hub.head(REPO_ID), (pushed.result, commits)
    assert first_url == f"{hub.endpoint}/{REPO_ID}/commit/{first_oid}"
    assert pushed.result["again"][1] == first_oid, (pushed.result, log)
    assert len(hub.requests("POST", rf"^/api/models/{REPO_ID}/commit/")) == 1, log


@pytest.mark.slow
def test_from_pretrained_pulls_the_pushed_policy(pushed):
    hub, tmp = pushed.hub, pushed.tmp
    out = tmp / "pulled"
    out.mkdir()
    n_before = len(hub.log)
    got = _run_client(hub, PULL_SCRIPT, [REPO_ID, str(out)], tmp / "pull_home", cwd=out)
    log = hub.log_text()

    for name in ("config.json", "model.safetensors"):
        assert [
            e
            for e in hub.log[n_before:]
            if e["method"] == "GET" and e["path"].endswith(f"/resolve/main/{name}")
        ], f"{name} was not downloaded from the fake hub\n{log}"
    assert got["weights_path"].startswith(str(tmp / "pull_home")), got["weights_path"]
    assert got["weights_sha256"] == _sha256(hub.repo_dir(REPO_ID) / "model.safetensors")
    assert got["card"] == (hub.repo_dir(REPO_ID) / "README.md").read_text()
    assert got["files"] == [".gitattributes", "README.md", "config.json", "model.safetensors"], got["files"]
    assert got["missing_repo_error"] == "FileNotFoundError", got["missing_repo_error"]

    pushed_steering = dataclasses.asdict(pushed.source.config.steering)
    assert got["config_type"] == "EmbodiSteerConfig"
    assert got["config_steering"] == pushed_steering
    assert got["policy_steering"] == pushed_steering
    # LeRobot >= 0.7 records where a config was loaded from (the repo id), not the path saved in it.
    assert got["pretrained_path"] == REPO_ID

    pulled = load_file(out / "pulled.safetensors")
    source = pushed.source.state_dict()
    assert pulled.keys() == source.keys(), sorted(set(pulled) ^ set(source))
    differ = [k for k in source if not torch.equal(pulled[k], source[k])]
    assert not differ, f"pulled tensors differ from the pushed ones: {differ[:10]}"
    assert {"action_codec.pos_max", "state_codec.abs_pos_max"} <= source.keys(), (
        "codec ranges not in the state"
    )
