# UFACTORY xArm6, 6-DoF. Start pose: gripper at [0.45, 0.0, 0.35] m from the base, pointing down.
name: xarm6
description: UFACTORY xArm6, 6-DoF
model: {path: ../models/xarm6/xarm6.urdf, format: urdf, license: Apache-2.0, notes: 'our own model from UFACTORY''s published
    kinematic parameters, simplified primitive collision geometry (no PyPI wheel for Python 3.12 ships an xArm6)'}
base_link: link_base
flange_link: link_eef
base_pose:
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, 0.0, 0.0]
flange_to_gripper:
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, 0.0, 0.0]
joints: [joint1, joint2, joint3, joint4, joint5, joint6]
continuous_joints: []
joint_limits: null
q_start: [0.0, -0.0491, -0.9902, 0.0, 1.0393, 1.5708]
collision_links: [link_base, link1, link2, link3, link4, link5, link6]
spheres_per_link: {default: 6, link2: 8, link3: 8}
spheres: spheres/xarm6.yaml
