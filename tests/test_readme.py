"""The README's examples are valid as printed: every TOML block parses and builds its plan, and the
``info`` keys it lists are the keys an environment returns."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from tuners.plans import plan_from_dict
from uuv_envs import MANUAL_GAINS
from uuv_envs.gains import N_GAINS

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.fixture(scope="module")
def readme() -> str:
    return README.read_text(encoding="utf-8")


def _toml_blocks(text: str) -> list[str]:
    return re.findall(r"^```toml\n(.*?)^```", text, flags=re.S | re.M)


def test_every_toml_block_parses_and_builds_its_plan(readme):
    blocks = _toml_blocks(readme)
    assert blocks, "the README has no ```toml block"
    for block in blocks:
        data = tomllib.loads(block)  # raises on the TOML defect of old (`[0.0, ...]`)
        plan = plan_from_dict(data, source="README.md")
        assert plan.name == data["name"]
        assert [s.name for s in plan.stages] == [s["name"] for s in data["stages"]]
        for stage, raw in zip(plan.stages, data["stages"]):
            assert stage.env_id == raw["env"] and stage.max_evaluations == raw["max_evaluations"]
            if "base_gains" in raw:
                assert len(raw["base_gains"]) == N_GAINS
                assert np.array_equal(np.asarray(stage.base_gains, dtype=float), np.asarray(raw["base_gains"], dtype=float))


def _listed_info_keys(text: str) -> set[str]:
    """The backticked names of the README's sentence "`info` holds ... ;"."""
    (sentence,) = re.findall(r"`info` holds (.*?);", text, flags=re.S)
    return set(re.findall(r"`(\w+)`", sentence))


def test_listed_info_keys_are_the_step_envs_info_keys(readme):
    env = gym.make("UUVStep-yaw")
    env.reset(seed=0)
    info = env.step(MANUAL_GAINS[15:18])[4]
    assert _listed_info_keys(readme) == set(info)
