"""Benchmark protocols: what success and a collision mean, how long an episode runs, which obstacles each task
gets and which guidance settings each task uses by default.

`paper` follows the authors' benchmark code (their ManiSkill fork and EmbodiSteer configs): any robot contact
with an obstacle (gripper included; the held object and the table excluded) or with a task fixture's walls sets a
sticky failure, success needs the task done with no such obstacle contact, episodes run the paper's 25 s (the
authors' 500 steps at ManiSkill's 20 Hz; 250 steps here), the obstacles sit where the forearm passes
(`sim.task_layouts`), and each task carries the paper's guidance settings. `legacy` is this project's earlier protocol (success after a contact counts, the protective
stop ends episodes, the task's own step limit, `random` obstacles), kept so older results reproduce.

Pure data: importing this module pulls in neither MuJoCo nor torch (the gym registration reads the horizons).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = [
    "CONTROL_HZ",
    "DEFAULT_PROTOCOL",
    "PROTOCOLS",
    "PROTOCOL_LAYOUT",
    "TASK_STEPS",
    "Protocol",
    "get_protocol",
]

# The simulator's control rate (Hz); every horizon in seconds becomes steps at this rate.
CONTROL_HZ = 10
# Each task's own step limit at CONTROL_HZ (the scripted plans take 60-95 steps).
TASK_STEPS = {"place": 120, "lever": 100, "mug": 120}
# The obstacles value that means "this protocol's layout for the task" (`Protocol.layouts`).
PROTOCOL_LAYOUT = "protocol"


# Guidance keeps d_safe from the bare fitted spheres in both protocols, not from the padded set that encloses the
# meshes (`steering.pad_spheres`, the policy's default for deployment): the task layouts leave the hand little
# room beyond d_safe (at place's earlier 0.05 m margin padding took EmbodiSteer's place TSR from 60 / 40 / 85 % to
# 15 / 15 / 35 % on UR5 / Panda / xArm6, results/safety/pads.md; at 0.03 m padded guidance gives 86.7 % on the three,
# results/faults/declared), and the committed rows were recorded so.
_BARE_SPHERES = {"pad_spheres": False}


@dataclass(frozen=True)
class Protocol:
    """One benchmark protocol (see the module doc)."""

    name: str
    # Success needs the task done with no obstacle contact at any earlier step (the paper's sticky failure).
    contact_fails: bool
    # Arm-link contacts with the task fixture's walls (`Task.fixture_walls`) count for COR (not for success),
    # as the authors' collision tracker counts the toaster's walls.
    fixture_contacts: bool
    # Episode length in seconds (None: each task's own TASK_STEPS).
    horizon_s: float | None
    # End the episode at the first collision. With contact_fails the outcome is then decided (TSR 0, COR 1);
    # only RWD (the highest reward) could still grow, so RWD reads the episode up to its first contact.
    end_on_contact: bool
    # The arm's protective stop (force / jam in contact) ends episodes.
    protective_stop: bool
    # Obstacles of `--obstacles=protocol` per task (a layout name of sim.layouts).
    layouts: dict[str, str] = field(default_factory=dict)
    # Steering settings per task (SteeringConfig field -> value) used unless the user sets that field.
    guidance: dict[str, dict[str, float | bool]] = field(default_factory=dict)
    # Obstacles of `embodisteer eval` / `reproduce` / `demo` when none are given.
    default_obstacles: str = PROTOCOL_LAYOUT

    def horizon_steps(self, task: str) -> int:
        """The episode's step limit for a task at CONTROL_HZ."""
        if task not in TASK_STEPS:
            raise ValueError(f"unknown task {task!r}; known tasks: {sorted(TASK_STEPS)}")
        if self.horizon_s is None:
            return TASK_STEPS[task]
        return int(math.ceil(self.horizon_s * CONTROL_HZ))

    def layout(self, task: str) -> str:
        """The obstacle layout this protocol gives a task."""
        if task not in self.layouts:
            raise ValueError(f"protocol {self.name!r} has no obstacle layout for task {task!r}")
        return self.layouts[task]

    def resolve_obstacles(self, obstacles: str, task: str) -> str:
        """`protocol` -> the task's layout; any other obstacles value as it is."""
        return self.layout(task) if obstacles == PROTOCOL_LAYOUT else obstacles

    def task_guidance(self, task: str) -> dict[str, float | bool]:
        """The steering defaults this protocol sets for a task (empty: the paper's global defaults)."""
        return dict(self.guidance.get(task, {}))


PROTOCOLS: dict[str, Protocol] = {
    "paper": Protocol(
        name="paper",
        contact_fails=True,
        fixture_contacts=True,
        # The authors evaluate 500 control steps at ManiSkill's default 20 Hz (their tasks register 80-120 steps,
        # 4-6 s; ours take 10-12 s at 10 Hz, so 25 s is 2.1-2.5 times our tasks' own limits).
        horizon_s=25.0,
        end_on_contact=True,
        protective_stop=False,
        layouts={"place": "place_row", "lever": "lever_box", "mug": "mug_boxes"},
        guidance={
            # The authors' PlaceToast config: gamma 1.5. d_safe comes with the layout (observation.d_safe): the
            # 0.03 m each layout leaves the tool, not the authors' 0.05 / 0.07 m (`sim.task_layouts.TASK_LAYOUT_D_SAFE`).
            "place": {"gamma": 1.5, **_BARE_SPHERES},
            # TurnOnFaucet / MakeCoffee: rotation weight 1.0 (post-hoc CBF too), CG scale 0.025 / 0.05.
            "lever": {"w_rot": 1.0, "rho": 0.025, **_BARE_SPHERES},
            "mug": {"w_rot": 1.0, "rho": 0.05, **_BARE_SPHERES},
        },
    ),
    "legacy": Protocol(
        name="legacy",
        contact_fails=False,
        fixture_contacts=False,
        horizon_s=None,
        end_on_contact=False,
        protective_stop=True,
        layouts={"place": "random", "lever": "random", "mug": "random"},
        guidance={task: dict(_BARE_SPHERES) for task in TASK_STEPS},
        default_obstacles="random",
    ),
}
DEFAULT_PROTOCOL = "paper"


def get_protocol(name: str) -> Protocol:
    """A protocol by name; the ValueError lists the known ones."""
    if name not in PROTOCOLS:
        raise ValueError(f"protocol={name!r} is not one of {sorted(PROTOCOLS)}")
    return PROTOCOLS[name]
