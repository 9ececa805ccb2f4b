# A tabletop reach with a low shelf board above the workspace and a pillar beside it: the end effector's
# path stays free while a raised elbow or a swung forearm runs into them. The table is not an obstacle
# (the gripper must touch it to grasp), as in the simulator.
name: shelf_and_pillar
d_safe: 0.05  # m, the margin guidance keeps around these obstacles
description: shelf board above the table front, pillar to the left of the reach, crossbar overhead, wall to the right
cuboids:
  - {name: shelf, xyz: [0.45, 0.0, 0.75], rpy: [0, 0, 0], half_extents: [0.15, 0.35, 0.015]}
  - {name: pillar, xyz: [0.25, 0.35, 0.35], rpy: [0, 0, 0.3], half_extents: [0.04, 0.04, 0.35]}
  - {name: crossbar, xyz: [0.2, 0.0, 0.95], rpy: [0, 0, 0], half_extents: [0.02, 0.5, 0.02]}
  - {name: side_wall, xyz: [0.1, -0.45, 0.4], rpy: [0, 0, 0], half_extents: [0.3, 0.015, 0.4]}
