"""LeRobot plugin entry point.

LeRobot imports every installed distribution whose name starts with `lerobot_policy_` when a CLI starts
(`lerobot-train`, `lerobot-eval`, `lerobot-rollout`, ...). Importing this module registers the `embodisteer`
policy type, the `embodisteer` env type with the benchmark's gymnasium ids, and the `embodisteer_sim` robot.
"""

import lerobot_embodisteer.deploy.config_embodisteer_sim  # noqa: F401  (RobotConfig "embodisteer_sim")
import lerobot_embodisteer.sim.lerobot_env  # noqa: F401  (EnvConfig "embodisteer" + the gym ids)
from lerobot_embodisteer.policy import (
    EmbodiSteerConfig,
    EmbodiSteerPolicy,
    make_embodisteer_pre_post_processors,
)

__all__ = ["EmbodiSteerConfig", "EmbodiSteerPolicy", "make_embodisteer_pre_post_processors"]
