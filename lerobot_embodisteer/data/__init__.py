"""Demonstrations written as LeRobotDataset v3."""
