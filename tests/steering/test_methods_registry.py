"""The method registry: one class per method, the same list as the config's choices, properties the sampler reads."""

from __future__ import annotations

import pytest

from lerobot_embodisteer.steering.config import METHODS, PAPER_METHODS, SteeringConfig
from lerobot_embodisteer.steering.methods import GUIDED_METHODS, METHOD_CLASSES, get_method


def test_registry_lists_the_config_methods_in_order():
    assert tuple(METHOD_CLASSES) == METHODS and set(PAPER_METHODS) <= set(METHODS)


def test_method_properties():
    assert GUIDED_METHODS == ("ee_sampling", "ee_cbf", "joint_cg", "embodisteer")
    assert [m for m in METHODS if get_method(m).joint_space] == ["joint", "joint_cg", "embodisteer"]
    assert not get_method("none").uses_arm and all(get_method(m).uses_arm for m in METHODS[1:])
    cfg = SteeringConfig(gamma=2.0, rho=0.3, n_candidates=5)
    assert [get_method(m).strength(cfg) for m in ("joint", "joint_cg", "embodisteer")] == [0.0, 0.3, 2.0]
    assert get_method("ee_sampling").rows_per_chunk(cfg) == 5 and get_method("ee").rows_per_chunk(cfg) == 1
    with pytest.raises(ValueError, match="not one of"):
        get_method("fancy")
