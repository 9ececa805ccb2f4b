"""The model card a checkpoint carries: LeRobot's own policy template (metadata, features, the dataset lerobot-train
used) followed by how this checkpoint deploys with EmbodiSteer, and an install line that works."""

from __future__ import annotations

import dataclasses
import json
from importlib import metadata
from importlib.resources import files
from pathlib import Path

from huggingface_hub import ModelCard, ModelCardData
from lerobot.common.train_utils import build_card_context

from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig
from lerobot_embodisteer.steering.config import SteeringConfig

__all__ = ["EVALUATION_FILE", "attach_evaluation", "install_line", "read_evaluation", "render_model_card"]

# Beside config.json: the benchmark rows a checkpoint was measured with (its card's Evaluation section).
EVALUATION_FILE = "evaluation.json"

_LIMITS = [
    "- Guidance does **not** guarantee collision-free motion. It corrects the sampled chunk's waypoints (not the",
    "  motion between them unless `steering.swept=true`) with one linearised constraint per step, on collision",
    "  spheres that approximate the arm's meshes (`embodisteer check-robot` reports how much of each mesh lies",
    "  outside them); a correction the tool cannot absorb is accepted as a remaining violation.",
    "- Only obstacles the policy is told about are avoided: a scene YAML, `observation.obstacles`, or a perceived",
    "  point cloud. Anything else in the cell is invisible to it.",
    "- Keeping the margin can cost the task: where obstacles sit closer to a required hand pose than `d_safe`,",
    "  the guided arm stops short (measured on the benchmark; see the Evaluation section).",
    "- On a real arm keep the guards on (joint limits, `steering.max_joint_step` per tick, hold on NaN) and the",
    "  robot's own protective stop; validate a new arm with `embodisteer check-robot` first.",
]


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


def read_evaluation(folder: str | Path | None) -> dict | None:
    """A checkpoint folder's evaluation.json, if it has one."""
    path = Path(folder) / EVALUATION_FILE if folder else None
    return json.loads(path.read_text()) if path is not None and path.is_file() else None


def attach_evaluation(
    folder: str | Path, rows: list[dict], protocol: str, command: str, machine: dict
) -> Path:
    """Write evaluation.json into a checkpoint folder and re-render its README.md with the Evaluation section."""
    from lerobot.configs.policies import PreTrainedConfig

    folder = Path(folder)
    evaluation = {"protocol": protocol, "command": command, "machine": machine, "rows": rows}
    (folder / EVALUATION_FILE).write_text(json.dumps(evaluation, indent=1))
    config = PreTrainedConfig.from_pretrained(folder)
    (folder / "README.md").write_text(render_model_card(config, evaluation=evaluation))
    return folder / EVALUATION_FILE


def _evaluation_section(evaluation: dict | None, config: EmbodiSteerConfig) -> list[str]:
    if not evaluation:
        return [
            "## Evaluation",
            "",
            "Not evaluated yet: `embodisteer eval --policy.path=THIS --robots=ur5,panda --methods=ee,embodisteer "
            "--card=true` measures TSR / COR on the benchmark and adds them here.",
        ]
    rows = evaluation["rows"]
    lines = [
        "## Evaluation",
        "",
        f"Measured with `{evaluation['command']}` on the `{evaluation['protocol']}` benchmark protocol "
        f"({evaluation['machine'].get('processor', '?')}, torch {evaluation['machine'].get('torch', '?')}). "
        "TSR: task success (under `paper`, only without obstacle contact); COR: episodes with an obstacle contact.",
        "",
        "| task | arm | method | obstacles | episodes | TSR % | COR % |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['task']} | {r['robot']} | {r['method']} | {r['obstacles']} | {r['n_episodes']} | "
            f"{r['tsr']:.1f} | {r['cor']:.1f} |"
        )
    arms = sorted({r["robot"] for r in rows if r["robot"] != "floating"})
    st = dataclasses.asdict(config.steering)
    changed = {
        k: v for k, v in st.items() if v != getattr(SteeringConfig(), k) and k not in ("method", "robot")
    }
    lines += [
        "",
        f"- **Arms validated on the benchmark:** {', '.join(arms) or 'none'}",
        f"- **Steering settings saved with this checkpoint (non-default):** {changed or 'the paper defaults'}"
        " (the protocol adds its per-task guidance settings unless a flag sets them)",
    ]
    return lines


def _lerobot_card(config: EmbodiSteerConfig, dataset_repo_id: str | None) -> str:
    """LeRobot's own card (its template and context) for this config."""
    c = config
    meta = getattr(c, "_runtime_dataset_meta", None)  # set by lerobot-train's make_policy
    context = build_card_context(None, meta, c.input_features, c.output_features)
    context.update(policy_repo_id=c.repo_id, base_model=None)
    data = ModelCardData(
        license=c.license or "apache-2.0",
        library_name="lerobot",
        pipeline_tag="robotics",
        tags=sorted({"robotics", "lerobot", "embodisteer", "diffusion-policy", *(c.tags or [])}),
        model_name="embodisteer",
        datasets=dataset_repo_id or (meta.repo_id if meta is not None else None),
    )
    template = files("lerobot.templates").joinpath("lerobot_modelcard_template.md").read_text("utf-8")
    # Rendered without the Hub's online YAML validation, so saving works offline.
    return str(ModelCard.from_template(data, template_str=template, **context)).rstrip()


def _deployment_section(config: EmbodiSteerConfig) -> list[str]:
    """The card's deployment lines: what the checkpoint is, how it steers, and the commands that run it."""
    c, st = config, config.steering
    base = str(c.pretrained_path) if c.pretrained_path else "trained from scratch (no base checkpoint)"
    deploy = (
        f"`{st.method}` on the `{st.robot}` arm"
        if st.uses_arm
        else "Cartesian (absolute end-effector targets)"
    )
    method = st.method if st.uses_arm else "embodisteer"
    return [
        "## EmbodiSteer deployment",
        "",
        "A diffusion policy over end-effector actions "
        + ("(UMI-relative) " if not c.is_absolute else f"(`{c.action_layout}`, a wrapped stock checkpoint) ")
        + "that deploys zero-shot on any arm with",
        "whole-body collision guidance (lerobot-embodisteer).",
        "",
        f"- **Base checkpoint:** {base}",
        f"- **Deployment:** {deploy}",
        f"- **Steering method:** `{st.method}`; **arm:** `{st.robot or 'none'}`; **scene:** `{st.scene or 'from observation'}`",
        f"- **Horizon / executed steps / inference steps:** {c.horizon} / {c.n_action_steps} / {c.num_inference_steps}",
        *(
            [
                f"- **Observation window:** the episode's first observation, then the {c.n_obs_steps} latest "
                "(`episode_start_memory`: call `policy.reset()` at every episode start)"
            ]
            if c.episode_start_memory
            else []
        ),
        *(
            [
                "- **Remembered target:** read from the episode's first camera frame by the checkpoint's localizer "
                f"(position{f', yaw modulo {360 // c.target_yaw_symmetry} deg' if c.target_yaw_symmetry else ''}"
                f"{'; and the object where it starts' if c.target_memory_object else ''}; "
                "`target_memory`: call `policy.reset()` at every episode start)"
            ]
            if c.target_memory
            else []
        ),
        *(
            [
                f"- **Camera mask:** the bottom {c.image_mask_bottom:.0%} of every camera frame's rows is blanked "
                "(`image_mask_bottom`: where an arm's own links appear in a wide wrist view)"
            ]
            if c.image_mask_bottom
            else []
        ),
        "",
        "```bash",
        install_line(),
        f"lerobot-eval --policy.path=REPO_ID --policy.steering.method={method} "
        f"--policy.steering.robot={st.robot or 'ur5'} --env.type=embodisteer --env.control_mode=joint "
        f"--env.robot={st.robot or 'ur5'}",
        f"lerobot-rollout --strategy.type=base --policy.path=REPO_ID --policy.steering.method={method} "
        f"--policy.steering.robot={st.robot or 'ur5'} --policy.steering.scene=CELL.yaml --robot.type=...",
        "```",
    ]


def render_model_card(
    config: EmbodiSteerConfig, dataset_repo_id: str | None = None, evaluation: dict | None = None
) -> str:
    """The card's Markdown (rendered without the Hub's online YAML validation, so saving works offline)."""
    return "\n".join(
        [
            _lerobot_card(config, dataset_repo_id),
            "",
            *_deployment_section(config),
            "",
            *_evaluation_section(evaluation, config),
            "",
            "## Safety and limits",
            "",
            *_LIMITS,
            "",
        ]
    )
