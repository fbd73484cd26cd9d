"""Masks from each affordance source, fresh arrays every call, and what `info` carries."""

import gymnasium as gym
import numpy as np

import tabletop


def test_masks_are_fresh_bool_arrays_that_match_info():
    env = tabletop.GridEnv("2x2")
    obs, info = env.reset(seed=0)
    first, second = env.action_masks(), env.action_masks()
    assert first.dtype == np.bool_ and first.shape == (7,)
    assert first is not second and first is not info["action_mask"]
    np.testing.assert_array_equal(first, info["action_mask"])
    first[:] = False
    assert env.action_masks().any()


def test_info_names_the_effect_status_and_truncation():
    env = tabletop.GridEnv("3x1", max_episode_steps=3)
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(0)
    assert info["effect"] == "picked_sponge" and info["status"] == "running"
    assert info["failure"] is None and info["truncation"] is None
    assert isinstance(reward, float) and type(terminated) is bool and type(truncated) is bool
    env.step(3)
    _, _, terminated, truncated, info = env.step(3)
    assert truncated and not terminated and info["truncation"] == "step limit"


def test_the_rules_source_is_the_perfect_oracle():
    rules = tabletop.GridEnv("3x2")
    oracle = tabletop.GridEnv("3x2", affordances="oracle", accuracy=1.0)
    rng = np.random.default_rng(0)
    for episode in range(10):
        rules.reset(seed=episode)
        oracle.reset(seed=episode)
        for _ in range(60):
            np.testing.assert_array_equal(rules.action_masks(), oracle.action_masks())
            a = int(rng.integers(7))
            _, _, te, tr, _ = rules.step(a)
            oracle.step(a)
            if te or tr:
                break


def test_a_noisy_oracle_is_fixed_by_the_seed_and_wrong_about_a_tenth():
    def masks(seed):
        env = tabletop.GridEnv("4x1", affordances="oracle", accuracy=0.9)
        truth = tabletop.GridEnv("4x1")
        env.reset(seed=seed)
        truth.reset(seed=seed)
        out, wrong, total = [], 0, 0
        rng = np.random.default_rng(1)
        for _ in range(200):
            m, t = env.action_masks(), truth.action_masks()
            out.append(m)
            wrong += int((m != t).sum())
            total += m.size
            a = int(rng.choice(np.flatnonzero(t)))
            _, _, te, tr, _ = env.step(a)
            truth.step(a)
            if te or tr:
                env.reset()
                truth.reset()
        return np.array(out), wrong / total

    a, error_a = masks(3)
    b, _ = masks(3)
    c, _ = masks(4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert 0.03 < error_a < 0.2


def test_none_affords_everything():
    env = tabletop.GridEnv("3x1", affordances="none")
    env.reset(seed=0)
    assert env.action_masks().all()


def test_features_observation_is_the_decoded_state():
    env = tabletop.GridEnv("3x1", observation="features")
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.int8 and obs.shape == (15,)
    # dirty 1 1 1 | arm 0 | cup 1 | sponge 0 | held none
    np.testing.assert_array_equal(obs, [1, 1, 1, 1, 0, 0, 0, 1, 0, 1, 0, 0, 1, 0, 0])
    assert env.decoded_state() == {"code": env.decoded_state()["code"], "dirty": [0, 1, 2], "arm": 0, "cup": 1, "sponge": 0, "held": None}


def test_ansi_render_draws_the_table():
    env = gym.make("tabletop/Grid-3x1-v0", render_mode="ansi")
    env.reset(seed=0)
    picture = env.render()
    assert picture.startswith("#As") and "#c" in picture
