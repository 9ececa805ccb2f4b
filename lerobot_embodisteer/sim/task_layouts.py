"""Task-relative obstacle layouts of the `paper` protocol, modelled on the authors' benchmark scenes.

Each is drawn per seed from the task's own key points (`Task.keypoints`: where the hand picks and where it
places), on the robot's side of the work, where the forearm and wrist pass while the hand works at a receptacle;
the boxes are the bounding boxes of the YCB objects the authors use (19-25 cm tall):

- `place_row` (PlaceToast): three boxes in a row beside the target on the side away from the object, 10 cm apart
  along the base -> target line (one nearer the base, one level with the target, one beyond), each at least
  `ROW_OFFSET` to the side and moved further out until the tool's path clears it, random yaw (the authors': 0.20 m
  beside the plate, 10 cm apart along the transfer path, which runs towards the robot there).
- `lever_box` (TurnOnFaucet): one box beside the faucet, towards the robot (the authors' sugar box).
- `mug_boxes` (MakeCoffee): up to five boxes, each present with p = 0.65, on the robot side of both
  receptacles (alternating), and a 30 cm wall (p = 0.7) across the line from the robot base to the middle of the
  transfer, short of the tool path: the authors' wall stands across a transfer their demos fly over at more than
  30 cm; ours travel at 18 cm, so a wall across the tool path would block the hand itself.

Pure geometry: nothing here looks at a method or at an outcome. Every layout keeps the floating gripper's path
free (checked by `scripts/layout_checks.py`, which also reports what the arms meet).
"""

from __future__ import annotations

import math

import numpy as np

from lerobot_embodisteer.embodiment.descriptor import Pose
from lerobot_embodisteer.scene.obstacles import Cuboid, Scene

__all__ = ["PAPER_D_SAFE", "TASK_LAYOUTS", "TASK_LAYOUT_D_SAFE", "YCB_HALF", "make_task_layout"]

# Half extents (m) of the YCB objects' bounding boxes the authors place: mustard bottle, cracker box, bleach
# cleanser, sugar box.
YCB_HALF = {
    "mustard": (0.048, 0.032, 0.095),
    "cracker": (0.080, 0.030, 0.105),
    "bleach": (0.050, 0.034, 0.125),
    "sugar": (0.045, 0.019, 0.088),
}
ROW_OFFSET = 0.10  # m, the row's nearest distance beside the target (moved out further where the tool passes)
# m, the boxes' places along the base -> target line from the target (negative: beyond it), 10 cm apart as the
# authors' (-0.10, 0, +0.10 along their transfer path).
ROW_BACK = (-0.10, 0.0, 0.10)
# The tool's reach around its path (m): the gripper's half width with its fingers open, and the height above the
# TCP its body and the wrist camera occupy; boxes keep TOOL_GAP more from it.
TOOL_RADIUS, TOOL_ABOVE, TOOL_GAP = 0.06, 0.12, 0.03
STEP_OUT = 0.01  # m, how far a box moves out per try until it clears the tool's path
# The boxes' heights relative to the YCB objects', per layout: the authors' own for place and mug. Taller boxes
# there met more arms (the scripted tool path through IK, `scripts/layout_checks.py`) but became unavoidable for
# the UR5 and the Panda by the whole-body oracle (1.07 x: 2 of 4 seeds avoidable). The faucet's hand works at
# 11 cm and every arm's body stays above the 17.5 cm sugar box (no contact in 8 seeds x 9 arms), so lever's box is
# twice as tall.
HEIGHT_SCALE = {"place_row": 1.0, "lever_box": 2.0, "mug_boxes": 1.0}
JITTER = 0.01  # m, uniform jitter of every placement (the authors': +-0.01)
LEVER_BACK, LEVER_SIDE = 0.10, 0.08  # m: the faucet box, towards the robot and to one side of the faucet
MUG_BACK = 0.12  # m, clutter boxes towards the robot from each receptacle's centre
MUG_BOX_P, MUG_WALL_P = 0.65, 0.7
WALL_HALF = (0.015, 0.12, 0.15)  # the authors' wall: 3 cm thick, 24 cm wide, 30 cm tall
WALL_FRAC = 0.55  # the wall's centre along base -> transfer midpoint (fraction of that distance)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-9)


def _footprint_distance(box: Cuboid, pts: np.ndarray) -> np.ndarray:
    """Horizontal distance (m) of points (N, 2) to the box's footprint (0 inside)."""
    c, yaw = np.asarray(box.pose.xyz[:2]), box.pose.rpy[2]
    rot = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])  # world -> box
    local = (pts - c) @ rot.T
    return np.linalg.norm(np.maximum(np.abs(local) - np.asarray(box.half_extents[:2]), 0.0), axis=1)


def _clear_of_path(box: Cuboid, outward: np.ndarray, path: np.ndarray) -> Cuboid:
    """The box moved along `outward` (in STEP_OUT steps) until the tool's path (T, 3 TCP positions) passes it
    with TOOL_GAP to spare; every box the tool comes near is moved, never removed."""
    top = 2 * box.half_extents[2]
    low = path[path[:, 2] < top + TOOL_ABOVE, :2]
    for _ in range(100):
        if not len(low) or float(_footprint_distance(box, low).min()) >= TOOL_RADIUS + TOOL_GAP:
            return box
        x, y, z = box.pose.xyz
        box = Cuboid(
            box.name,
            Pose((x + STEP_OUT * outward[0], y + STEP_OUT * outward[1], z), box.pose.rpy),
            box.half_extents,
        )
    return box


def _ycb(name: str, kind: str, xy: np.ndarray, yaw: float, layout: str) -> Cuboid:
    hx, hy, hz = YCB_HALF[kind]
    half = (hx, hy, hz * HEIGHT_SCALE[layout])
    return Cuboid(name, Pose((float(xy[0]), float(xy[1]), half[2]), (0.0, 0.0, float(yaw))), half)


def place_row(kp: dict, path: np.ndarray, rng: np.random.Generator) -> tuple[Cuboid, ...]:
    """Three YCB boxes in a row beside the target, away from the object (module doc)."""
    t, o = np.asarray(kp["target"], float), np.asarray(kp["object"], float)
    radial = _unit(t)
    side = np.array([-radial[1], radial[0]])
    if float(side @ (t - o)) < 0:  # the side away from the object: the hand arrives from the other one
        side = -side
    kinds = list(rng.permutation(["mustard", "cracker", "bleach"]))
    lateral = ROW_OFFSET + rng.uniform(-JITTER, JITTER)
    out = []
    for i, back in enumerate(ROW_BACK):
        xy = t - (back + rng.uniform(-JITTER, JITTER)) * radial + lateral * side
        box = _ycb(f"row{i}_{kinds[i]}", kinds[i], xy, rng.uniform(0.0, 2 * math.pi), "place_row")
        out.append(_clear_of_path(box, side, path))
    return tuple(out)


def lever_box(kp: dict, path: np.ndarray, rng: np.random.Generator) -> tuple[Cuboid, ...]:
    """One sugar box beside the faucet, towards the robot (module doc)."""
    f = np.asarray(kp["target"], float)
    radial = _unit(f)
    side = np.array([-radial[1], radial[0]]) * (1.0 if rng.random() < 0.5 else -1.0)
    xy = f - (LEVER_BACK + rng.uniform(-JITTER, JITTER)) * radial + (LEVER_SIDE + rng.uniform(0, 0.05)) * side
    box = _ycb(
        "sink_box_sugar", "sugar", xy, math.atan2(radial[1], radial[0]) + rng.uniform(-0.2, 0.2), "lever_box"
    )
    return (_clear_of_path(box, side, path),)


def mug_boxes(kp: dict, path: np.ndarray, rng: np.random.Generator) -> tuple[Cuboid, ...]:
    """Clutter boxes towards the robot from both receptacles and a wall across the forearm's sweep (module doc)."""
    o, t = np.asarray(kp["object"], float), np.asarray(kp["target"], float)
    kinds = ("bleach", "cracker", "mustard", "cracker", "bleach")
    out = []
    for i, kind in enumerate(kinds):
        present = rng.random() < MUG_BOX_P
        ref, other = (t, o) if i % 2 == 0 else (o, t)
        radial = _unit(ref)
        side = np.array([-radial[1], radial[0]])
        if float(side @ (ref - other)) < 0:  # away from the other receptacle
            side = -side
        k = i // 2  # the receptacle's first, second, third box: further along its side
        xy = ref - (MUG_BACK + rng.uniform(0.0, 0.03)) * radial + (0.1 * k + rng.uniform(0, 0.03)) * side
        box = _ycb(f"clutter{i}_{kind}", kind, xy, rng.uniform(0.0, 2 * math.pi), "mug_boxes")
        if present:
            out.append(_clear_of_path(box, side, path))
    wall_present = rng.random() < MUG_WALL_P
    mid = 0.5 * (o + t)
    radial = _unit(mid)
    xy = (WALL_FRAC + rng.uniform(-0.05, 0.05)) * mid
    yaw = math.atan2(radial[1], radial[0]) + rng.uniform(
        -0.1, 0.1
    )  # local x along base -> midpoint: across it
    if wall_present:
        wall = Cuboid("wall", Pose((float(xy[0]), float(xy[1]), WALL_HALF[2]), (0.0, 0.0, yaw)), WALL_HALF)
        out.append(_clear_of_path(wall, -radial, path))
    return tuple(out)


TASK_LAYOUTS = {"place_row": place_row, "lever_box": lever_box, "mug_boxes": mug_boxes}
# The authors' d_safe per task (PlaceToast 0.05 m, TurnOnFaucet and MakeCoffee 0.07 m), for their scenes.
PAPER_D_SAFE = {"place_row": 0.05, "lever_box": 0.07, "mug_boxes": 0.07}
# d_safe (m) per layout: TOOL_GAP, the room every layout guarantees the tool (`_clear_of_path`). Our boxes stand
# closer to the work than the authors' (place's row 10 cm beside the target, theirs 20 cm: our arms work 0.37-0.52 m
# from the base and their forearms pass above boxes placed further out), and a margin larger than the gap the
# layout leaves the tool makes guidance hold the hand off its own target. Measured, EmbodiSteer TSR / COR %
# (results/protocol/README.md): place on UR5 / Panda / xArm6 60/5, 50/5, 90/0 at 0.05 m (seeds 10000-10019), 100/0
# on all three at 0.03 m (10000-10009); over the 9 arms lever 57.2 / 0 at 0.07 m vs 87.8 / 2.2 at 0.03 m (seeds
# 10000-10019), mug 6.7 / 30.0 vs 83.3 / 11.1 (10000-10009; results/protocol/d_safe_scan.json).
# `--policy.steering.d_safe=...` overrides it.
TASK_LAYOUT_D_SAFE = {name: TOOL_GAP for name in PAPER_D_SAFE}


def make_task_layout(name: str, task, params: dict, rng: np.random.Generator) -> Scene:
    """One seed's draw of a task layout as a Scene with its d_safe: from the task's key points and the scripted
    tool path of its parameters (the same for every arm)."""
    from lerobot_embodisteer.sim.arm import HOME_TCP
    from lerobot_embodisteer.sim.tasks import expert_actions

    path = expert_actions(task.keyframes(params), HOME_TCP, 0.0)[:, :3]
    return Scene(name, TASK_LAYOUTS[name](task.keypoints(params), path, rng), d_safe=TASK_LAYOUT_D_SAFE[name])
