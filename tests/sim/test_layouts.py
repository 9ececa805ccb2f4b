"""Obstacle layouts: names, seeded draws and the margins they state."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_embodisteer.sim.layouts import LAYOUT_D_SAFE, LAYOUTS, check_layout_name, make_layout
from lerobot_embodisteer.sim.tasks import make_task


def test_random_layouts_are_seeded_and_named_layouts_fixed():
    task = make_task("place")
    params = task.sample(np.random.default_rng([3, 0]))
    a = make_layout("random", task, params, np.random.default_rng([3, 1]))
    b = make_layout("random", task, params, np.random.default_rng([3, 1]))
    assert a == b and len(a.cuboids) >= 1 and a.d_safe == LAYOUT_D_SAFE["random"]
    for name, elements in LAYOUTS.items():
        s1 = make_layout(name, task, params, np.random.default_rng(0))
        s2 = make_layout(name, task, params, np.random.default_rng(1))
        assert (
            s1 == s2 and [c.name for c in s1.cuboids] == list(elements) and s1.d_safe == LAYOUT_D_SAFE[name]
        )
    assert make_layout("none", task, params, np.random.default_rng(0)).cuboids == ()


def test_unknown_layout_names_the_options():
    with pytest.raises(ValueError, match="unknown obstacles 'nowhere'.*random"):
        check_layout_name("nowhere")
