# UFACTORY xArm7, 7-DoF. Start pose: gripper at [0.45, 0.0, 0.35] m from the base, pointing down.
name: xarm7
description: UFACTORY xArm7, 7-DoF
model: {package: example-robot-data, path: cmeel.prefix/share/example-robot-data/robots/xarm_description/urdf/xarm7.urdf,
  format: urdf, license: BSD-3-Clause, notes: example-robot-data xarm_description; collision STL}
base_link: link_base
flange_link: link_eef
base_pose:
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, 0.0, 0.0]
flange_to_gripper:
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, 0.0, 0.0]
joints: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]
continuous_joints: []
joint_limits: null
q_start: [0.0256, -0.0354, -0.0254, 0.9802, -0.0011, 1.0156, -1.57]
collision_links: [link_base, link1, link2, link3, link4, link5, link6, link7]
spheres_per_link: {default: 6}
spheres: spheres/xarm7.yaml
