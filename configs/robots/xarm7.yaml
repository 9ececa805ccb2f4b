# UFACTORY xArm7, 7-DoF.
# Verified (pytorch-kinematics 0.10, MuJoCo 4.0.1): pk chain link_base -> link_eef has exactly `joints`;
# pk flange FK == MuJoCo body pose to 2e-08 m over 8 random configs.
# link_eef = link7 frame = tool flange (z out of the flange).
# q_start: gripper frame at (0.5, 0.0, 0.35) m from the base, z = (0.0, 0.0, -1.0) (down),
#   fingers open along (0.0, 1.0, 0.0); elbow up; forward = base +x.
name: xarm7
description: UFACTORY xArm7, 7-DoF
model:
  package: example-robot-data
  path: cmeel.prefix/share/example-robot-data/robots/xarm_description/urdf/xarm7.urdf
  format: urdf
  license: BSD-3-Clause
  notes: "UFACTORY xarm_description via example-robot-data 6.0.0. Collision = the visual STL meshes (2.1 MB) via package://example-robot-data/...; fusestatic=false for link_eef; no inertia fix. Has <transmission>/<gazebo>/<ros2_control>: pk 0.10 parses it raw (warnings only)."
base_link: link_base
flange_link: link_eef
base_pose: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
flange_to_gripper: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
joints: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]
continuous_joints: []
joint_limits: null
q_start: [-0.0421, 0.1252, 0.0439, 1.1722, -0.0063, 1.0471, -1.5661]
collision_links: [link_base, link1, link2, link3, link4, link5, link6, link7]
spheres_per_link: {default: 6, link2: 8, link3: 8, link4: 8, link5: 8, link7: 4}
spheres: spheres/xarm7.yaml
rated_torque: [50, 50, 30, 30, 30, 20, 20]  # Nm
rated_velocity: [3.14, 3.14, 3.14, 3.14, 3.14, 3.14, 3.14]  # rad/s
rated_source: "UFACTORY xArm7 limits: the example-robot-data URDF effort limits MuJoCo imports, max joint speed 180 deg/s"
