"""The `embodisteer` subcommands' options as dataclasses, parsed by draccus as LeRobot's own CLIs are.

Flags are `--name=value`; `--config_path=FILE.yaml` reads any of them from a file; `--help` shows each option with
its default and choices. One name per concept in every subcommand: `--policy.path`, `--policy.device`, `--tasks`,
`--robots`, `--methods` and `--obstacles` (comma-separated; where one is needed, one), `--episodes`, `--seed`,
`--out`. Steering settings of the checkpoint are overridden as in lerobot-eval: `--policy.steering.gamma=2`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import draccus
from draccus.utils import DecodingError

# Pure-data modules (no MuJoCo, torch or LeRobot), so `--help` stays fast.
from lerobot_embodisteer.sim.expert_noise import ExpertNoise
from lerobot_embodisteer.sim.protocol import DEFAULT_PROTOCOL as PROTOCOL
from lerobot_embodisteer.sim.protocol import PROTOCOL_LAYOUT, PROTOCOLS
from lerobot_embodisteer.sim.seeds import EVAL_SEED
from lerobot_embodisteer.wrist_camera import WRIST_FOVY_DEG

# Choices as types, so draccus lists them in --help and refuses others. The policy config's and the depth sensor's
# own live in modules that import torch, so these are copies a test keeps equal (configuration_embodisteer.PRESETS /
# ENV_STATE_CONDITIONINGS, sim.depth.OBSTACLE_SOURCES).
Protocol = Literal[tuple(PROTOCOLS)]
ObstacleSource = Literal["known", "depth"]
Backend = Literal["local", "ray"]
Preset = Literal["paper", "cpu", "tiny"]
EnvStateConditioning = Literal["absolute", "relative"]

__all__ = [
    "COMMANDS",
    "BenchCmd",
    "CheckRobotCmd",
    "CheckPhysicsCmd",
    "CollectCmd",
    "CommaList",
    "DemoCmd",
    "EvalCmd",
    "ExportSceneCmd",
    "FitSpheresCmd",
    "PolicyArgs",
    "RecordCmd",
    "ReproduceConfig",
    "RayArgs",
    "RobotsCmd",
    "SemicolonList",
    "StartPoseCmd",
    "TaskPaths",
    "WrapCmd",
]


class CommaList(list):
    """A list of names: comma-separated on the command line (`--tasks=place,lever`), a list in a YAML file."""


class SemicolonList(list):
    """A list of specs that contain commas: semicolon-separated on the command line (`--ablations="gamma;rho=1,5"`)."""


class TaskPaths(dict):
    """task -> path: `TASK=PATH,...` on the command line, a mapping in a YAML file."""


def _items(raw: str, sep: str) -> list[str]:
    return [x.strip() for x in raw.split(sep) if x.strip()]


def _decode_task_paths(raw: object, path: tuple[str, ...]) -> TaskPaths:
    if isinstance(raw, dict):
        return TaskPaths(raw)
    out = TaskPaths()
    for spec in _items(str(raw), ","):
        task, sep, value = spec.partition("=")
        if not sep:
            raise DecodingError(path, f"expects TASK=PATH,..., got {spec!r}")
        out[task] = value
    return out


# A flag's string is split; a YAML file's list or mapping is taken as is.
draccus.decode.register(
    CommaList, lambda raw, path: CommaList(_items(raw, ",") if isinstance(raw, str) else raw)
)
draccus.decode.register(
    SemicolonList, lambda raw, path: SemicolonList(_items(raw, ";") if isinstance(raw, str) else raw)
)
draccus.decode.register(TaskPaths, _decode_task_paths)
draccus.encode.register(CommaList, list)
draccus.encode.register(SemicolonList, list)
draccus.encode.register(TaskPaths, dict)


@dataclass
class PolicyArgs:
    """The checkpoint (any `--policy.steering.FIELD=VALUE` overrides its steering settings)."""

    path: str | None = None  # checkpoint folder (a pretrained_model) or Hub repo id
    device: str = "cpu"  # cpu | cuda


@dataclass
class RayArgs:
    """Where and how wide the Ray backend runs."""

    # unset: start a local Ray instance with `workers` CPUs; `auto`: join the running cluster (`ray start --head`);
    # or a head node's address (`ray://host:10001`, `host:6379`)
    address: str | None = None
    workers: int = 2  # actors evaluating units at once (one CPU and one torch thread each)
    max_retries: int = 2  # times a unit is retried after its worker died


@dataclass
class RobotsCmd:
    """List the registered arms (name, joints, model source, licence, collision spheres)."""


@dataclass
class CheckRobotCmd:
    """Validate arm descriptors: FK vs MuJoCo, Jacobian vs finite differences, spheres, home pose, reach."""

    robots: str = "ur5"  # comma-separated registered arms or descriptor YAML paths
    json: bool = False  # print only the JSON result lines
    configs: int = 50  # random configurations to test
    seed: int = 0  # seed of the random configurations


@dataclass
class CheckPhysicsCmd:
    """Push test per arm: sweep the pan joint into a 3 cm beam; penetration (mm) and pass-through per speed."""

    robots: str = ""  # comma-separated registered arms or descriptor YAML paths (empty: every registered arm)
    json: bool = False  # print only the JSON result lines
    # comma-separated pan sweep speeds (rad/s; the servo caps them at the rated speed)
    speeds: str = "0.5,2,5"


@dataclass
class StartPoseCmd:
    """The joint configuration at the benchmark's home TCP (a `q_start:` line for the descriptor)."""

    robots: str = "ur5"  # comma-separated registered arms or descriptor YAML paths


@dataclass
class FitSpheresCmd:
    """Fit collision spheres for arms from their collision meshes and write the sphere files."""

    robots: str = "all"  # comma-separated arms or descriptor YAML paths; all = every arm and the gripper
    gripper: bool = False  # also fit the shared gripper
    seed: int = 0  # seed of the fit (and of the surface sample the pads are computed on)
    # keep the spheres as they are and only (re)compute each sphere's pad (the growth that makes the set enclose
    # the collision mesh) in the arm's sphere file (and in the shared gripper's with --gripper=true)
    pads_only: bool = False


@dataclass
class CollectCmd:
    """Scripted floating-gripper demos written as a LeRobotDataset v3."""

    tasks: str = "place"  # one task: place | lever | mug
    episodes: int = 200  # episodes to roll out (failures are not saved)
    out: str = "data/place"  # dataset root folder
    repo_id: str | None = None  # dataset repo id (default local/embodisteer_TASK)
    images: bool = False  # also record the 96x96 wrist camera
    # how the wrist frames are stored: video (LeRobot's default) | image (PNG per frame: no video decode while
    # training, the faster choice on a CPU)
    frames: str = "video"
    seed: int = 0  # first episode seed
    # the wrist camera's vertical field of view (deg), recorded in the dataset; 80 = the benchmark's default
    wrist_fovy: float = WRIST_FOVY_DEG
    # obstacle layouts the demos are recorded in, cycled per episode (none,protocol: every other demo among the
    # benchmark's boxes, so a wrist-camera policy has seen them); none | protocol | a layout name | a scene YAML
    obstacles: CommaList = field(default_factory=lambda: CommaList(["none"]))
    # the executed plans' perturbation (DART): a smooth random TCP offset in free-space travel while the recorded
    # action stays the plan's, so the demos hold the way back to the expert's path; off while all its
    # sigmas are 0
    noise: ExpertNoise = field(default_factory=ExpertNoise)


@dataclass
class EvalCmd:
    """Roll a checkpoint out over tasks x robots x methods x obstacle settings x seeds: TSR, RWD, COR, SSR."""

    policy: PolicyArgs = field(default_factory=PolicyArgs)  # the checkpoint (path, device)
    tasks: str = "place"  # comma-separated: place | lever | mug
    robots: str = "ur5"  # comma-separated registered arms, descriptor YAML paths or floating
    # comma-separated: none | ee | joint | ee_sampling | ee_cbf | joint_cg | embodisteer
    methods: str = "ee,embodisteer"
    # comma-separated: protocol (the protocol's layout per task) | none | random | a layout name | a scene name or
    # YAML path
    obstacles: str = PROTOCOL_LAYOUT
    protocol: Protocol = PROTOCOL  # paper (no-contact success, 25 s) | legacy
    episodes: int = 10  # episodes (seeds) per combination
    seed: int = EVAL_SEED  # first seed (held out: `collect` writes demos from seed 0)
    videos: int = 0  # episodes per combination to record as MP4
    out: str = "outputs/eval"  # output folder (episodes.jsonl, summary.json, videos/)
    # arms stop (episode failed) on contact force > 150 N or a jam in contact; unset = the protocol's (paper: off,
    # the first contact ends the episode; legacy: on)
    protective_stop: bool | None = None
    # known = the policy reads the cuboids; depth = the depth cameras' point cloud (rows labelled <obstacles>-depth)
    obstacle_source: ObstacleSource = "known"
    # write the rows into the checkpoint folder (evaluation.json) and its model card's Evaluation section
    card: bool = False
    # local = this process | ray = one Ray unit per task x arm (OUT/units/...; --ray.*; known obstacles, no videos)
    backend: Backend = "local"
    # the Ray backend: --ray.address, --ray.workers, --ray.max_retries
    ray: RayArgs = field(default_factory=RayArgs)


@dataclass
class ReproduceConfig:
    """The paper end to end: demos -> lerobot-train -> six methods x arms x tasks -> tables and plots (resumable).

    `embodisteer reproduce`'s options and the config of `eval.reproduce.reproduce(cfg)`, one dataclass; the defaults
    are the full benchmark with a CPU-sized policy. Empty task / arm / method lists mean all of them
    (`eval.reproduce.resolved` fills them in and names a bad field).
    """

    policy: PolicyArgs = field(default_factory=PolicyArgs)  # policy.device trains and evaluates; path unused
    # output folder: demos, training runs, evaluations, tables; stages whose outputs exist are skipped (resume)
    out: Path = Path("outputs/repro")
    tasks: CommaList = field(default_factory=CommaList)  # place | lever | mug (empty: all three)
    # registered arms or descriptor YAML paths (empty: every registered arm)
    robots: CommaList = field(default_factory=CommaList)
    methods: CommaList = field(default_factory=CommaList)  # methods (empty: the six of the paper)
    # obstacle settings (see `embodisteer eval --help`)
    obstacles: CommaList = field(default_factory=lambda: CommaList(["none", PROTOCOL_LAYOUT]))
    protocol: Protocol = PROTOCOL  # benchmark rules (see `embodisteer eval --help`)
    episodes: int = 20  # episodes (seeds) per task x arm x method x setting
    seed: int = 0  # first demo seed (and lerobot-train's seed)
    eval_seed: int = EVAL_SEED  # first evaluation seed (must not overlap the demo seeds)
    demos: int = 400  # scripted demos per task
    # Record the wrist camera and train on it and the EE state only (the paper's observations)
    images: bool = False
    wrist_fovy: float = WRIST_FOVY_DEG  # the wrist camera's vertical field of view (deg) for --images demos
    # The state policies' object poses: relative (in the gripper frame, results/training.md) | absolute (world frame)
    env_state_conditioning: EnvStateConditioning = "relative"
    preset: Preset = "cpu"  # U-Net size: paper | cpu | tiny
    steps: int = 12000  # lerobot-train steps per task
    batch_size: int = 64  # lerobot-train batch size
    lr: float = 1e-3  # lerobot-train peak learning rate (cosine schedule)
    ema: bool = True  # keep LeRobot's EMA of the weights (--ema.type=warmup) and evaluate the EMA checkpoint
    n_action_steps: int = 4  # actions executed per chunk
    jobs: int = 1  # parallel evaluation processes (local backend)
    backend: Backend = "local"  # local (a process pool of --jobs) | ray (Ray actors: --ray.*)
    # the Ray backend: --ray.address, --ray.workers, --ray.max_retries
    ray: RayArgs = field(default_factory=RayArgs)
    # TASK=PATH,...: evaluate these checkpoints instead of training
    checkpoints: TaskPaths = field(default_factory=TaskPaths)
    # semicolon-separated: gamma | lambda_cbf | schedule | rho | d_safe, optionally NAME=v1,v2 (eval.ablations)
    ablations: SemicolonList = field(default_factory=SemicolonList)
    ablation_robots: CommaList = field(default_factory=CommaList)  # arms for the ablations (empty: --robots)
    ablation_tasks: CommaList = field(default_factory=CommaList)  # tasks for the ablations (empty: --tasks)
    ablation_episodes: int | None = None  # episodes per ablation row (empty: --episodes)
    eval_batch: int = 10  # episodes run in lockstep (batched policy calls)
    floating: bool = True  # also the base policy on the floating gripper
    # export this task's checkpoint (float16) to OUT/embedded/ (none: skip)
    embed_task: str | None = "place"
    # steering overrides for every evaluation as lerobot-eval takes them (`--steering.gamma=2`); the command line's
    # `--policy.steering.FIELD=VALUE` flags are added here
    overrides: list[str] = field(default_factory=list)
    progress: bool = True  # progress bars on the console


@dataclass
class DemoCmd:
    """The main job: the embedded checkpoint, ee vs embodisteer on three arms with obstacles, in about a minute."""

    # policy.path: another checkpoint instead of the embedded one
    policy: PolicyArgs = field(default_factory=PolicyArgs)
    tasks: str = "place"  # one task: place | lever | mug
    robots: str = "ur5,panda,xarm6"  # comma-separated arms or descriptor YAML paths
    obstacles: str = PROTOCOL_LAYOUT  # protocol | random | a layout name | a scene name or YAML path
    protocol: Protocol = PROTOCOL  # benchmark rules (see `embodisteer eval --help`)
    episodes: int = 20  # episodes (seeds) per arm and method
    seed: int = EVAL_SEED  # first seed (held out from the embedded policy's demos, seeds 0-399)
    rrd: bool = True  # also write a rerun recording of one episode
    # Also write one EE | EmbodiSteer video per arm (640 x 480 views, labelled) + GIF
    side_by_side: bool = True
    out: str = "embodisteer_demo"  # output folder (videos, .rrd, summary)


@dataclass
class RecordCmd:
    """Record one episode as a rerun .rrd file (headless): spheres by clearance, base vs steered chunks, denoising."""

    policy: PolicyArgs = field(default_factory=PolicyArgs)  # the checkpoint (path, device)
    tasks: str = "place"  # one task
    robots: str = "ur5"  # one arm
    methods: str = "embodisteer"  # one method
    obstacles: str = PROTOCOL_LAYOUT  # protocol | random | a layout name | a scene name or YAML path
    protocol: Protocol = PROTOCOL  # benchmark rules (see `embodisteer eval --help`)
    seed: int = EVAL_SEED  # the episode's seed (default: `embodisteer demo`'s first, held out)
    out: str = "episode.rrd"  # the .rrd file to write


@dataclass
class ExportSceneCmd:
    """Write the obstacles of one benchmark episode (task, arm, layout, seed) as a scene YAML."""

    tasks: str = "place"  # one task
    robots: str = "ur5"  # one arm
    obstacles: str = PROTOCOL_LAYOUT  # protocol | random | a layout name | a scene name or YAML path
    protocol: Protocol = PROTOCOL  # whose layout `protocol` means
    seed: int = EVAL_SEED  # the episode's seed (default: `embodisteer demo`'s first, held out)
    out: str = "scene.yaml"  # the YAML file to write


@dataclass
class BenchCmd:
    """Runtime breakdown per inference call (ee, joint, embodisteer) and the steering / base-policy ratio."""

    policy: PolicyArgs = field(default_factory=PolicyArgs)  # policy.device: cpu | cuda; path unused
    robots: str = "panda"  # one arm
    scene: str = "shelf_and_pillar"  # obstacle scene
    preset: str = "cpu,paper"  # U-Net size(s), comma-separated: cpu | paper | tiny
    repeats: int = 20  # timed calls per method (after warm-up)
    threads: int = 0  # torch CPU threads (0 = leave as is)
    compile: bool = False  # also time embodisteer with steering.compile=true
    out: str | None = None  # also write the table and the JSON summary to this Markdown file


@dataclass
class WrapCmd:
    """Wrap a stock LeRobot `diffusion` checkpoint (absolute EE actions) as an `embodisteer` one, weights shared."""

    # --policy.path: the stock checkpoint folder or Hub repo id
    policy: PolicyArgs = field(default_factory=PolicyArgs)
    out: str = "outputs/wrapped"  # folder of the wrapped checkpoint (lerobot-eval --policy.path=OUT)
    # The stock action's layout: auto (read from the training dataset's action names) | absolute_axis_angle |
    # absolute_quat_wxyz | absolute_quat_xyzw | absolute_rot6d | absolute_rpy ([xyz, rotation, gripper]).
    action_layout: str = "auto"


COMMANDS = {
    "robots": RobotsCmd,
    "check-robot": CheckRobotCmd,
    "check-physics": CheckPhysicsCmd,
    "start-pose": StartPoseCmd,
    "fit-spheres": FitSpheresCmd,
    "collect": CollectCmd,
    "eval": EvalCmd,
    "reproduce": ReproduceConfig,
    "demo": DemoCmd,
    "record": RecordCmd,
    "export-scene": ExportSceneCmd,
    "bench": BenchCmd,
    "wrap": WrapCmd,
}
