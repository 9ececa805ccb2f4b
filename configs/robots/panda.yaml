# Franka Emika Panda, 7-DoF. Start pose: gripper at [0.45, -0.0, 0.35] m from the base, pointing down.
name: panda
description: Franka Emika Panda, 7-DoF
model: {package: example-robot-data, path: cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf,
  format: urdf, license: Apache-2.0, notes: example-robot-data panda_description (franka_ros); the vendor hand below panda_link8
    is not used}
base_link: panda_link0
flange_link: panda_link8
base_pose:
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, 0.0, 0.0]
flange_to_gripper:
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, 0.0, 0.0]
joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
continuous_joints: []
joint_limits: null
q_start: [0.0125, -0.1789, -0.0125, -2.5005, -0.0031, 2.3215, 1.5731]
collision_links: [panda_link0, panda_link1, panda_link2, panda_link3, panda_link4, panda_link5, panda_link6, panda_link7]
spheres_per_link: {default: 6, panda_link5: 8}
spheres: spheres/panda.yaml
