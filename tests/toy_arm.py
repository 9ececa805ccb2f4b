"""A toy URDF generated in code for the kinematics tests (no robot packages needed)."""

# A 5-joint arm with fixed links between joints, odd axes and rpy offsets, one prismatic joint and a
# branch (a fixed camera link off the chain): exercises every case of chain folding.
TOY_URDF = """<?xml version="1.0"?>
<robot name="toy">
  <link name="world_mount"/>
  <link name="base"><collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <joint name="mount" type="fixed"><parent link="world_mount"/><child link="base"/>
    <origin xyz="0 0 0.05" rpy="0 0 0.3"/></joint>
  <link name="l1"><collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="l2"><collision><origin xyz="0.2 0 0"/><geometry><box size="0.4 0.08 0.08"/></geometry></collision></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0.02 0.3" rpy="0.4 -0.2 0.1"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <link name="l2b"/>
  <joint name="l2_fixed" type="fixed"><parent link="l2"/><child link="l2b"/><origin xyz="0.4 0 0" rpy="0 0.5 0"/></joint>
  <link name="l3"><collision><origin xyz="0.1 0 0"/><geometry><box size="0.2 0.06 0.06"/></geometry></collision></link>
  <joint name="j3" type="revolute"><parent link="l2b"/><child link="l3"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0.6 0 0.8"/><limit lower="-2.5" upper="2.5" effort="1" velocity="1"/></joint>
  <link name="l4"><collision><geometry><box size="0.05 0.05 0.1"/></geometry></collision></link>
  <joint name="j4" type="prismatic"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.2 0 0" rpy="1.0 0 0"/><axis xyz="1 0 0"/><limit lower="-0.1" upper="0.1" effort="1" velocity="1"/></joint>
  <link name="l5"><collision><origin xyz="0 0 0.03"/><geometry><box size="0.06 0.06 0.06"/></geometry></collision></link>
  <joint name="j5" type="continuous"><parent link="l4"/><child link="l5"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="cam"><collision><geometry><box size="0.03 0.03 0.03"/></geometry></collision></link>
  <joint name="cam_fixed" type="fixed"><parent link="l3"/><child link="cam"/><origin xyz="0.05 0.05 0" rpy="0 0 1"/></joint>
  <link name="flange"/>
  <joint name="flange_fixed" type="fixed"><parent link="l5"/><child link="flange"/><origin xyz="0 0 0.06" rpy="0 0 0.7"/></joint>
</robot>
"""
TOY_JOINTS = ["j1", "j2", "j3", "j4", "j5"]


def toy_kinematics(toy_urdf):
    """The toy arm with 24 random collision spheres (seeded), float64."""
    import numpy as np
    import torch

    from lerobot_embodisteer.embodiment.descriptor import ModelSource
    from lerobot_embodisteer.embodiment.model_source import build_pk_chain
    from lerobot_embodisteer.geometry.kinematics import ArmKinematics, fold_chain

    chain = build_pk_chain(ModelSource(str(toy_urdf)), toy_urdf)
    folded = fold_chain(chain, "world_mount", "flange", TOY_JOINTS, np.eye(4))
    rng = np.random.default_rng(1)
    anchors = rng.integers(0, 6, 24)
    return ArmKinematics(
        folded, np.eye(4), anchors, rng.normal(0, 0.08, (24, 3)), rng.uniform(0.02, 0.05, 24), torch.float64
    )
