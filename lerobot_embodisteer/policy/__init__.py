"""LeRobot policy plugin: the Cartesian diffusion policy with EmbodiSteer deployment (`--policy.type=embodisteer`)."""

from lerobot_embodisteer.policy.configuration_embodisteer import EmbodiSteerConfig
from lerobot_embodisteer.policy.modeling_embodisteer import EmbodiSteerPolicy
from lerobot_embodisteer.policy.processor_embodisteer import make_embodisteer_pre_post_processors

__all__ = ["EmbodiSteerConfig", "EmbodiSteerPolicy", "make_embodisteer_pre_post_processors"]
