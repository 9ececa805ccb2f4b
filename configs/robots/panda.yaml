# Franka Emika Panda, 7-DoF.
# Verified (pytorch-kinematics 0.10, MuJoCo 4.0.1): pk chain panda_link0 -> panda_link8 has exactly `joints`;
# pk flange FK == MuJoCo body pose to 2e-08 m over 8 random configs.
# panda_link8 = flange (z out of the flange; the Franka hand would sit at -45 deg yaw on it, ours mounts with identity).
# q_start: gripper frame at (0.5, 0.0, 0.35) m from the base, z = (0.0, 0.0, -1.0) (down),
#   fingers open along (0.0, 1.0, 0.0); elbow up; forward = base +x.
name: panda
description: Franka Emika Panda, 7-DoF
model:
  package: example-robot-data
  path: cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf
  format: urdf
  license: Apache-2.0
  notes: "example-robot-data panda_description (franka_ros, Apache-2.0); collision STL meshes. The file also holds the Franka hand (panda_hand, fingers) beyond the flange: not used. (cuRobo's copy in curobo-metal needs torch >= 2.13, which LeRobot 0.6 cannot install.)"
base_link: panda_link0
flange_link: panda_link8
base_pose: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
flange_to_gripper: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
continuous_joints: []
joint_limits: null
q_start: [0.026, -0.0364, -0.026, -2.3378, -0.0013, 2.3014, -1.5699]
collision_links: [panda_link0, panda_link1, panda_link2, panda_link3, panda_link4, panda_link5, panda_link6, panda_link7]
spheres_per_link: {default: 6, panda_link0: 8, panda_link1: 8, panda_link2: 8, panda_link3: 8, panda_link4: 8, panda_link5: 10}
spheres: spheres/panda.yaml
rated_torque: [87, 87, 87, 87, 12, 12, 12]  # Nm
rated_velocity: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]  # rad/s
rated_source: "Franka Emika Panda datasheet (tau_max 87 / 12 Nm, dq_max 2.175 / 2.61 rad/s), equal to the example-robot-data URDF limits"
