"""Shared fixtures: small models generated in code (no network, no robot packages needed)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch
from toy_arm import TOY_URDF

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("MUJOCO_GL", "egl")
torch.set_num_threads(1)


@pytest.fixture(scope="session")
def toy_urdf(tmp_path_factory) -> Path:
    """Path of the toy URDF."""
    path = tmp_path_factory.mktemp("toy") / "toy.urdf"
    path.write_text(TOY_URDF)
    return path
