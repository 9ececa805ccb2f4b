"""LeRobot plugin entry: LeRobot imports this distribution-named module at CLI start-up (name prefix discovery)."""

import lerobot_embodisteer  # noqa: F401
