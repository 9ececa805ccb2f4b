# Rethink Robotics Sawyer, 7-DoF.
# Verified (pytorch-kinematics 0.10, MuJoCo 4.0.1): pk chain right_arm_base_link -> right_l6 has exactly `joints`;
# pk flange FK == MuJoCo body pose to 1e-08 m over 8 random configs.
# right_l6 is the last arm link; its mounting face (Intera's right_hand frame) is 0.0245 m along its z, rotated +90 deg about z.
# q_start: gripper frame at (0.5, 0.0, 0.35) m from the base, z = (0.0, 0.0, -1.0) (down),
#   fingers open along (0.0, -1.0, 0.0); elbow up; forward = base +x.
name: sawyer
description: Rethink Robotics Sawyer, 7-DoF
model:
  package: robosuite
  path: robosuite/models/assets/bullet_data/sawyer_description/urdf/sawyer_arm.urdf
  format: urdf
  license: MIT
  notes: "sawyer_arm.urdf from robosuite 1.5.2's bullet_data (robosuite MIT; sawyer_description package.xml says BSD). Collision = 8 primitives (no collision meshes); visuals DAE/STL are discarded by MuJoCo's URDF import, so no package:// resolution is needed. The file has no right_hand link: flange_to_gripper carries Intera's right_l6 -> right_hand transform (0.0245 m, yaw +90 deg). No head/pedestal."
base_link: right_arm_base_link
flange_link: right_l6
base_pose: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
flange_to_gripper: {xyz: [0.0, 0.0, 0.0245], rpy: [0.0, 0.0, 1.5707963268]}
joints: [right_j0, right_j1, right_j2, right_j3, right_j4, right_j5, right_j6]
continuous_joints: []
joint_limits: null
q_start: [-0.2123, -1.3546, -0.1492, 1.9655, 0.0389, 0.9626, -0.2058]
collision_links: [right_arm_base_link, right_l0, right_l1, right_l2, right_l3, right_l4, right_l5, right_l6]
spheres_per_link: {default: 6, right_l2: 10, right_l4: 10}
spheres: spheres/sawyer.yaml
rated_torque: [80, 80, 40, 40, 9, 9, 9]  # Nm
rated_velocity: [1.74, 1.328, 1.957, 1.957, 3.485, 3.485, 4.545]  # rad/s
rated_source: "Rethink Sawyer limits from the robosuite sawyer_arm.urdf (effort and velocity attributes)"
