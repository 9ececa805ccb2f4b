"""An `Embodiment`: a validated descriptor joined to its parsed model, joint limits, spheres and kinematics."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytorch_kinematics as pk
import torch

from lerobot_embodisteer.embodiment.descriptor import DescriptorError, GripperDescriptor, RobotDescriptor
from lerobot_embodisteer.embodiment.model_source import build_pk_chain, resolve_model_path
from lerobot_embodisteer.embodiment.registry import DEFAULT_GRIPPER, gripper_yaml_path, robot_yaml_path
from lerobot_embodisteer.embodiment.spheres import LinkSpheres, read_spheres
from lerobot_embodisteer.geometry.kinematics import ArmKinematics, FoldedChain, fold_chain

__all__ = ["Embodiment", "load_embodiment", "load_gripper", "GRIPPER_LINK"]

# Key of the gripper's spheres in sphere files and in `Embodiment.sphere_links`.
GRIPPER_LINK = "gripper"

logger = logging.getLogger(__name__)


@dataclass
class Embodiment:
    """One arm carrying the shared gripper, ready for kinematics and clearance queries."""

    descriptor: RobotDescriptor
    gripper: GripperDescriptor
    model_path: Path
    chain: pk.Chain
    folded: FoldedChain
    lower: np.ndarray  # (D,) rad; -inf for continuous joints
    upper: np.ndarray  # (D,)
    continuous: np.ndarray  # (D,) bool
    spheres: LinkSpheres | None
    _kin_cache: dict = field(default_factory=dict, repr=False)

    @property
    def name(self) -> str:
        """Registered name of the arm."""
        return self.descriptor.name

    @property
    def dof(self) -> int:
        """Arm joints D."""
        return self.descriptor.dof

    @property
    def q_start(self) -> np.ndarray:
        """Start configuration (D,) in radians."""
        return np.array(self.descriptor.q_start)

    def flange_to_gripper(self) -> tuple[int, np.ndarray]:
        """(anchor frame index, anchor frame -> gripper frame) for the mounted gripper."""
        anchor, rel = self.folded.link_anchor[self.descriptor.flange_link]
        return anchor, rel @ self.descriptor.flange_to_gripper.matrix()

    def sphere_table(self) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
        """Every sphere as (link name, anchor frame index, centre in the anchor frame, radius)."""
        if self.spheres is None:
            raise DescriptorError(
                f"{self.name}: no collision spheres loaded (file {self.descriptor.spheres_path()})"
            )
        names, anchors, centers, radii = [], [], [], []
        for link, (c, r) in self.spheres.links.items():
            if link == GRIPPER_LINK:
                anchor, rel = self.flange_to_gripper()
            elif link in self.folded.link_anchor:
                anchor, rel = self.folded.link_anchor[link]
            else:
                raise DescriptorError(
                    f"{self.descriptor.spheres_path()}: link {link!r} is not rigidly attached to the arm "
                    f"{self.name} (known links: {sorted(self.folded.link_anchor)})"
                )
            names += [link] * len(r)
            anchors += [anchor] * len(r)
            centers.append(c @ rel[:3, :3].T + rel[:3, 3])
            radii.append(r)
        return names, np.array(anchors, dtype=np.int64), np.concatenate(centers), np.concatenate(radii)

    def set_spheres(self, spheres: LinkSpheres | None) -> None:
        """Replace the collision spheres (the cached kinematics modules are rebuilt on next use)."""
        self.spheres = spheres
        self._kin_cache.clear()

    def sphere_pads(self) -> np.ndarray:
        """Each sphere's pad (m, `sphere_table` order) that makes the padded set enclose its link's mesh."""
        missing = [link for link in self.spheres.links if link not in self.spheres.pads]
        if missing:
            # An older or hand-written file: pad now (a second or so) and say how to store the pads.
            from lerobot_embodisteer.embodiment.link_geometry import gripper_mesh, link_meshes
            from lerobot_embodisteer.embodiment.sphere_pad import pad_link_spheres

            meshes = link_meshes(self, [link for link in missing if link != GRIPPER_LINK])
            if GRIPPER_LINK in missing:
                meshes[GRIPPER_LINK] = gripper_mesh(self.gripper)
            sub = LinkSpheres({link: self.spheres.links[link] for link in missing})
            pad_link_spheres(sub, meshes)
            self.spheres.pads.update(sub.pads)
            logger.warning(
                "%s: sphere file %s has no pads for %s; computed them now (store them with `embodisteer "
                "fit-spheres %s --pads_only=true`)",
                self.name,
                self.descriptor.spheres_path(),
                missing,
                self.name,
            )
        return np.concatenate([self.spheres.pads[link] for link in self.spheres.links])

    def kinematics(
        self, dtype: torch.dtype = torch.float32, device: torch.device | str = "cpu", padded: bool = False
    ) -> ArmKinematics:
        """The batched kinematics module (built once per dtype/device/padding, then reused); padded: each
        sphere's radius grown by its pad, the enclosing set guidance keeps d_safe from."""
        key = (dtype, str(device), bool(padded))
        if key not in self._kin_cache:
            if self.spheres is not None:
                _, anchors, centers, radii = self.sphere_table()
                if padded:
                    radii = radii + self.sphere_pads()
            else:
                anchors, centers, radii = np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0)
            kin = ArmKinematics(
                self.folded, self.descriptor.base_pose.matrix(), anchors, centers, radii, dtype=dtype
            )
            self._kin_cache[key] = kin.to(device)
        return self._kin_cache[key]

    def limit_tensors(
        self, dtype: torch.dtype = torch.float32, device: torch.device | str = "cpu"
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Joint limits (D,) as tensors, built once per dtype/device (inference calls reuse them)."""
        key = ("limits", dtype, str(device))
        if key not in self._kin_cache:
            self._kin_cache[key] = tuple(
                torch.as_tensor(x, dtype=dtype, device=device) for x in (self.lower, self.upper)
            )
        return self._kin_cache[key]

    def sample_q(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Uniform random configurations within limits (continuous joints over [-pi, pi])."""
        lo = np.where(self.continuous, -math.pi, self.lower)
        hi = np.where(self.continuous, math.pi, self.upper)
        return rng.uniform(lo, hi, size=(n, self.dof))

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Whether each configuration (..., D) respects the joint limits."""
        return ((q >= self.lower - tol) & (q <= self.upper + tol)).all(-1)


def _limits(desc: RobotDescriptor, chain: pk.Chain) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    names = chain.get_joint_parameter_names()
    lo_all, hi_all = (np.asarray(x, dtype=np.float64) for x in chain.get_joint_limits())
    lower, upper = np.empty(desc.dof), np.empty(desc.dof)
    cont = np.array([j in desc.continuous_joints for j in desc.joints])
    for i, j in enumerate(desc.joints):
        k = names.index(j)
        lower[i], upper[i] = lo_all[k], hi_all[k]
        if desc.joint_limits and j in desc.joint_limits:
            lower[i], upper[i] = desc.joint_limits[j]
        if cont[i]:
            # pytorch-kinematics reports (0, 0) for continuous joints; they must stay unbounded, not pinned to 0.
            lower[i], upper[i] = -np.inf, np.inf
        elif not lower[i] < upper[i]:
            raise DescriptorError(
                f"{desc.source_file}: joint {j!r} has limits ({lower[i]}, {upper[i]}) in the model; list it in "
                "continuous_joints or give joint_limits"
            )
    return lower, upper, cont


def load_gripper(name_or_path: str | Path = DEFAULT_GRIPPER) -> GripperDescriptor:
    """The shared gripper descriptor."""
    return GripperDescriptor.from_yaml(gripper_yaml_path(name_or_path))


def load_embodiment(
    name_or_path: str | Path | RobotDescriptor,
    gripper: str | Path = DEFAULT_GRIPPER,
    *,
    require_spheres: bool = True,
) -> Embodiment:
    """Load an arm by registered name, YAML path or descriptor, with the shared gripper and its spheres."""
    desc = (
        name_or_path
        if isinstance(name_or_path, RobotDescriptor)
        else RobotDescriptor.from_yaml(robot_yaml_path(name_or_path))
    )
    grip = load_gripper(gripper)
    path = resolve_model_path(desc.model, desc.root_dir)
    chain = build_pk_chain(desc.model, path)
    for link in (desc.base_link, desc.flange_link, *desc.collision_links):
        if chain.find_link(link) is None:
            raise DescriptorError(f"{desc.source_file}: link {link!r} is not in {path.name}")
    flange_to_tcp = desc.flange_to_gripper.matrix() @ grip.tcp_matrix()
    try:
        folded = fold_chain(chain, desc.base_link, desc.flange_link, desc.joints, flange_to_tcp)
    except ValueError as err:
        raise DescriptorError(f"{desc.source_file}: {err}") from None
    lower, upper, cont = _limits(desc, chain)
    q0 = np.array(desc.q_start)
    bad = [
        j
        for j, v, lo, hi in zip(desc.joints, q0, lower, upper, strict=True)
        if not lo - 1e-9 <= v <= hi + 1e-9
    ]
    if bad:
        raise DescriptorError(f"{desc.source_file}: q_start is outside the joint limits for {bad}")
    spheres = None
    if require_spheres or desc.spheres_path().is_file():
        spheres = read_spheres(desc.spheres_path())
        gpath = grip.spheres_path()
        if GRIPPER_LINK not in spheres.links and gpath.is_file():
            g = read_spheres(gpath)
            spheres.links[GRIPPER_LINK] = g.links[GRIPPER_LINK]
            if GRIPPER_LINK in g.pads:
                spheres.pads[GRIPPER_LINK] = g.pads[GRIPPER_LINK]
    emb = Embodiment(desc, grip, path, chain, folded, lower, upper, cont, spheres)
    if spheres is not None:
        emb.sphere_table()  # a sphere file of another arm is refused now, naming its links
    return emb
