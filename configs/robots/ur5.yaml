# Universal Robots UR5, 6-DoF. Start pose: gripper at [0.45, 0.0, 0.35] m from the base, pointing down.
name: ur5
description: Universal Robots UR5, 6-DoF
model: {package: example-robot-data, path: cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf,
  format: urdf, license: BSD-3-Clause, notes: example-robot-data ur_description (ros-industrial); collision STL}
base_link: base_link
flange_link: tool0
base_pose:
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, 0.0, 0.0]
flange_to_gripper:
  xyz: [0.0, 0.0, 0.0]
  rpy: [0.0, 0.0, 0.0]
joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint]
continuous_joints: []
joint_limits: null
q_start: [-0.245, -1.6701, 1.8749, -1.7756, -1.5708, -0.245]
collision_links: [base_link, shoulder_link, upper_arm_link, forearm_link, wrist_1_link, wrist_2_link, wrist_3_link, ee_link]
spheres_per_link: {default: 6, upper_arm_link: 10, forearm_link: 10}
spheres: spheres/ur5.yaml
