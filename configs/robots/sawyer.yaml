# Rethink Robotics Sawyer, 7-DoF. Start pose: gripper at [0.45, 0.0, 0.35] m from the base, pointing down.
name: sawyer
description: Rethink Robotics Sawyer, 7-DoF
model: {package: robosuite, path: robosuite/models/assets/bullet_data/sawyer_description/urdf/sawyer_arm.urdf, format: urdf,
  license: MIT (robosuite), notes: 'robosuite bullet_data sawyer_arm.urdf (primitive collision geometry); install with `pip
    install --no-deps robosuite==1.5.2`: its own dependencies are not needed to read the file'}
base_link: right_arm_base_link
flange_link: right_l6
base_pose:
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, 0.0, 0.0]
flange_to_gripper:
  xyz: [0.0, 0.0, 0.0245]
  rpy: [0.0, 0.0, 1.5707963267948966]
joints: [right_j0, right_j1, right_j2, right_j3, right_j4, right_j5, right_j6]
continuous_joints: []
joint_limits: null
q_start: [-0.233, -1.4695, -0.1639, 2.0934, 0.0203, 0.9483, 2.9082]
collision_links: [right_arm_base_link, right_l0, right_l1, right_l2, right_l3, right_l4, right_l5, right_l6]
spheres_per_link: {default: 6, right_l0: 8}
spheres: spheres/sawyer.yaml
