"""The EmbodiSteer method: pure torch, no LeRobot and no MuJoCo imports."""
