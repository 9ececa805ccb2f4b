"""Deployment on a robot through LeRobot's `lerobot-rollout`: motor names, the joint-state input and real-arm
guards of the policy's processors, and `embodisteer_sim`, a LeRobot `Robot` backed by the MuJoCo arm."""
