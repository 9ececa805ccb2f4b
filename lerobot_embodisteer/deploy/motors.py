"""Names a robot gives the arm's motors, and the layout of `observation.state` on a robot that has no EE sensor.

LeRobot's follower arms report `<motor>.pos` floats; `lerobot-rollout` packs them, in the order of the policy's
`action_feature_names` when the names match, into observation.state and dispatches the action tensor to the
same names. Deployed with steering, the state is [D arm joints (rad), gripper (m)], followed by the task state
(`TASK_STATE_NAMES`) when the checkpoint conditions on `observation.environment_state`.
"""

from __future__ import annotations

from collections.abc import Sequence

from lerobot_embodisteer.sim.tasks import ENV_STATE_NAMES

__all__ = ["TASK_STATE_NAMES", "action_names", "joint_motors"]

# observation.environment_state of the benchmark tasks: object pose then target pose (xyz, quaternion wxyz).
TASK_STATE_NAMES = tuple(f"{name}.pos" for name in ENV_STATE_NAMES)


def joint_motors(joints: Sequence[str], motors: Sequence[str] | None) -> list[str]:
    """Robot motor name of each descriptor joint (`motors` in joint order, default the joint names)."""
    if motors is None:
        return list(joints)
    if len(motors) != len(joints):
        raise ValueError(
            f"steering.motors has {len(motors)} names {list(motors)} but the arm has {len(joints)} joints "
            f"{list(joints)}: give one robot motor name per joint, in this order"
        )
    return list(motors)


def action_names(joints: Sequence[str], motors: Sequence[str] | None, gripper_motor: str) -> list[str]:
    """The joint-target action as the robot names it: `<motor>.pos` per joint, then `<gripper_motor>.pos`."""
    return [f"{m}.pos" for m in joint_motors(joints, motors)] + [f"{gripper_motor}.pos"]
