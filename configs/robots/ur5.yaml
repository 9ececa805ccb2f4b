# Universal Robots UR5, 6-DoF.
# Verified (pytorch-kinematics 0.10, MuJoCo 4.0.1): pk chain base_link -> tool0 has exactly `joints`;
# pk flange FK == MuJoCo body pose to 1e-08 m over 8 random configs.
# tool0 = ISO tool flange (z out of the flange). ee_link (x out of the flange, 1 cm collision box) is NOT used.
# q_start: gripper frame at (0.5, 0.0, 0.35) m from the base, z = (0.0, 0.0, -1.0) (down),
#   fingers open along (0.0, -1.0, 0.0); elbow up; forward = base +x.
name: ur5
description: Universal Robots UR5, 6-DoF
model:
  package: example-robot-data
  path: cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
  format: urdf
  license: BSD-3-Clause
  notes: "ros-industrial ur_description via example-robot-data 6.0.0 (wheel LICENSE file BSD-2-Clause, metadata BSD-3-Clause). Collision meshes are STL via package://example-robot-data/... (resolve to cmeel.prefix/share/example-robot-data); visuals are DAE (MuJoCo's URDF import discards them). Needs fusestatic=false for tool0. No inertia fix. pk parses it raw (has <transmission>/<gazebo>: harmless)."
base_link: base_link
flange_link: tool0
base_pose: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
flange_to_gripper: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
continuous_joints: []
joint_limits: null
q_start: [-0.2201, -1.5481, 1.758, -1.7807, -1.5708, -0.2201]
collision_links: [base_link, shoulder_link, upper_arm_link, forearm_link, wrist_1_link, wrist_2_link, wrist_3_link]
spheres_per_link: {default: 6, upper_arm_link: 10, forearm_link: 10, wrist_1_link: 4, wrist_2_link: 4, wrist_3_link: 4}
spheres: spheres/ur5.yaml
rated_torque: [150, 150, 150, 28, 28, 28]  # Nm
rated_velocity: [3.1416, 3.1416, 3.1416, 3.1416, 3.1416, 3.1416]  # rad/s
rated_source: "Universal Robots UR5 specification (size-3 joints 150 Nm, size-1 wrist joints 28 Nm, 180 deg/s), equal to the URDF effort limits MuJoCo imports"
