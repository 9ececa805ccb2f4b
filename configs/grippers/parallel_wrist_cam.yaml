# The one shared parallel gripper with a wrist camera that every arm carries (as in the paper).
# Frame: origin at the mounting face, z = approach direction (out of the flange), x = finger opening.
name: parallel_wrist_cam
description: Two-finger parallel gripper (85 mm stroke) with a wrist camera looking along the approach axis
tcp: {xyz: [0.0, 0.0, 0.13], rpy: [0.0, 0.0, 0.0]}   # grasp centre between the fingertips
finger_travel_m: 0.0425                               # each finger, fully open (0 = closed)
# Collision geometry; fingers are modelled fully open so the spheres cover every opening.
boxes:
  - {name: coupling, center: [0.0, 0.0, 0.0125], half_extents: [0.035, 0.035, 0.0125]}
  - {name: palm, center: [0.0, 0.0, 0.055], half_extents: [0.055, 0.03, 0.03]}
  - {name: finger_left, center: [0.0475, 0.0, 0.115], half_extents: [0.0075, 0.011, 0.03]}
  - {name: finger_right, center: [-0.0475, 0.0, 0.115], half_extents: [0.0075, 0.011, 0.03]}
  - {name: camera, center: [0.0, 0.05, 0.04], half_extents: [0.02, 0.02, 0.015]}
camera: {xyz: [0.0, 0.05, 0.055], rpy: [0.0, 0.0, 0.0]}  # optical axis = +z (towards the fingertips)
spheres: spheres/parallel_wrist_cam.yaml
n_spheres: 14
