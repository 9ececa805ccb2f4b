# Flexiv Rizon 4, 7-DoF. Start pose: gripper at [0.45, 0.0, 0.35] m from the base, pointing down.
name: rizon4
description: Flexiv Rizon 4, 7-DoF
model: {path: ../models/rizon4/rizon4.urdf, format: urdf, license: Apache-2.0, notes: 'our own model from Flexiv''s published
    kinematics (as in MuJoCo Menagerie''s flexiv_rizon4), simplified primitive collision geometry (no PyPI wheel ships a Rizon
    4)'}
base_link: base_link
flange_link: flange
base_pose:
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, 0.0, 0.0]
flange_to_gripper:
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, 0.0, 0.0]
joints: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]
continuous_joints: []
joint_limits: null
q_start: [0.1907, -0.1833, 0.0619, 2.3498, -0.0197, 0.9619, -1.3031]
collision_links: [base_link, link1, link2, link3, link4, link5, link6, link7]
spheres_per_link: {default: 6}
spheres: spheres/rizon4.yaml
