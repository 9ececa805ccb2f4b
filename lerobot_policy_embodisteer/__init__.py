"""LeRobot plugin entry point.

LeRobot imports every installed distribution whose name starts with `lerobot_policy_` when a CLI starts
(`lerobot-train`, `lerobot-eval`, ...). Importing this module registers the `embodisteer` policy type, the
`embodisteer` env type and the benchmark's gymnasium ids.
"""

import lerobot_embodisteer.sim.registration  # noqa: F401  (gym ids + EnvConfig "embodisteer")
from lerobot_embodisteer.policy import (
    EmbodiSteerConfig,
    EmbodiSteerPolicy,
    make_embodisteer_pre_post_processors,
)

__all__ = ["EmbodiSteerConfig", "EmbodiSteerPolicy", "make_embodisteer_pre_post_processors"]
