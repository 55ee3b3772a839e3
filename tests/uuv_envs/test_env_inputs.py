"""Inputs an adversarial user gives the environments: a string for ``loops``, a seed list of the wrong length."""

from __future__ import annotations

import gymnasium as gym
import pytest

import uuv_envs  # noqa: F401  (registers the environments)


@pytest.mark.parametrize("env_id", ["UUVStep-x", "UUVSquare"])
@pytest.mark.parametrize("loops", ["xy", "x", "yaw"])
def test_a_string_for_loops_is_refused_naming_loops_and_the_expected_form(env_id, loops):
    # a str is a sequence of letters: 'xy' must not become ('x', 'y'), nor 'x' a one-loop tuple by accident
    with pytest.raises(TypeError, match=r"'loops'.*sequence of DOF names"):
        gym.make(env_id, loops=loops)


@pytest.mark.parametrize("loops", [3, 1.5, {"x": 1}.keys()])
def test_a_non_sequence_for_loops_is_a_type_error(loops):
    with pytest.raises(TypeError, match="'loops'"):
        gym.make("UUVStep-x", loops=loops)


def test_a_one_element_list_of_dof_names_is_accepted():
    assert gym.make("UUVStep-x", loops=["yaw"]).unwrapped.loops == ("yaw",)


@pytest.mark.parametrize("seed", [[0, 1], [0, 1, 2, 3, 4], []])
def test_vector_reset_refuses_a_seed_list_whose_length_is_not_num_envs(seed):
    env = gym.make_vec("UUVStep-x", num_envs=4, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match=r"'seed'.*num_envs = 4"):
        env.reset(seed=seed)


def test_vector_reset_accepts_an_int_or_a_list_of_num_envs_seeds():
    env = gym.make_vec("UUVStep-x", num_envs=4, vectorization_mode="vector_entry_point")
    assert env.reset(seed=[5, 6, 7, 8])[0].shape == (4, 18)
    assert env.reset(seed=5)[0].shape == (4, 18)
