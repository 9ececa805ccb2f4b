"""The model card a checkpoint carries: LeRobot's own policy template (metadata, features, the dataset lerobot-train
used) followed by how this checkpoint deploys with EmbodiSteer, and an install line that works."""

from __future__ import annotations

import json
from importlib import metadata
from importlib.resources import files

from huggingface_hub import ModelCard, ModelCardData
from lerobot.common.train_utils import build_card_context

from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig

__all__ = ["install_line", "render_model_card"]


def install_line() -> str:
    """A pip command that installs this plugin as it is installed here (PEP 610 direct URL: a source checkout or a
    VCS commit), or its released version from the package index."""
    dist = metadata.distribution("lerobot_policy_embodisteer")
    try:
        info = json.loads(dist.read_text("direct_url.json") or "null")
    except (OSError, ValueError):
        info = None
    if info and "vcs_info" in info:
        vcs = info["vcs_info"]
        return f'pip install "lerobot_policy_embodisteer @ {vcs["vcs"]}+{info["url"]}@{vcs["commit_id"]}"'
    if info and info.get("url", "").startswith("file://"):
        return f'pip install "lerobot_policy_embodisteer @ {info["url"]}"  # the source checkout it was saved from'
    return f"pip install lerobot_policy_embodisteer=={dist.version}"


def render_model_card(config: EmbodiSteerConfig, dataset_repo_id: str | None = None) -> str:
    """The card's Markdown (rendered without the Hub's online YAML validation, so saving works offline)."""
    c, st = config, config.steering
    meta = getattr(c, "_runtime_dataset_meta", None)  # set by lerobot-train's make_policy
    context = build_card_context(None, meta, c.input_features, c.output_features)
    context.update(policy_repo_id=c.repo_id, base_model=None)
    data = ModelCardData(
        license=c.license or "apache-2.0", library_name="lerobot", pipeline_tag="robotics",
        tags=sorted({"robotics", "lerobot", "embodisteer", "diffusion-policy", *(c.tags or [])}),
        model_name="embodisteer", datasets=dataset_repo_id or (meta.repo_id if meta is not None else None),
    )  # fmt: skip
    template = files("lerobot.templates").joinpath("lerobot_modelcard_template.md").read_text("utf-8")
    # Rendered without the Hub's online YAML validation, so saving works offline.
    card = str(ModelCard.from_template(data, template_str=template, **context)).rstrip()
    base = str(c.pretrained_path) if c.pretrained_path else "trained from scratch (no base checkpoint)"
    deploy = (
        f"`{st.method}` on the `{st.robot}` arm"
        if st.uses_arm
        else "Cartesian (absolute end-effector targets)"
    )
    method = st.method if st.uses_arm else "embodisteer"
    return "\n".join(
        [
            card,
            "",
            "## EmbodiSteer deployment",
            "",
            "A diffusion policy over UMI-relative end-effector actions that deploys zero-shot on any arm with",
            "whole-body collision guidance (lerobot-embodisteer).",
            "",
            f"- **Base checkpoint:** {base}",
            f"- **Deployment:** {deploy}",
            f"- **Steering method:** `{st.method}`; **arm:** `{st.robot or 'none'}`; **scene:** `{st.scene or 'from observation'}`",
            f"- **Horizon / executed steps / inference steps:** {c.horizon} / {c.n_action_steps} / {c.num_inference_steps}",
            "",
            "```bash",
            install_line(),
            f"lerobot-eval --policy.path=REPO_ID --policy.steering.method={method} "
            f"--policy.steering.robot={st.robot or 'ur5'} --env.type=embodisteer --env.control_mode=joint "
            f"--env.robot={st.robot or 'ur5'}",
            f"lerobot-rollout --strategy.type=base --policy.path=REPO_ID --policy.steering.method={method} "
            f"--policy.steering.robot={st.robot or 'ur5'} --policy.steering.scene=CELL.yaml --robot.type=...",
            "```",
            "",
        ]
    )
