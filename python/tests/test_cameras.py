"""Cameras under Gymnasium: the ``cameras`` observation, ``rgb_array`` renders, RecordVideo,
and the physics vector env against single envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tabletop


def _checked(env):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"images": ["rgb", "depth", "segmentation"]},
        {"cameras": ["wrist"], "images": ["segmentation"]},
    ],
)
def test_camera_observations_pass_the_checker(kwargs):
    env = tabletop.PhysicsEnv("3x1", observation="cameras", max_episode_steps=6, **kwargs)
    _checked(env)
    obs, _ = env.reset(seed=1)
    assert obs in env.observation_space
    names = kwargs.get("cameras", ["front", "wrist"])
    images = kwargs.get("images", ["rgb", "depth"])
    assert set(obs) == {"state", "features"} | {f"{c}_{i}" for c in names for i in images}
    if "rgb" in images:
        assert obs[f"{names[0]}_rgb"].shape == (128, 128, 3)
        assert obs[f"{names[0]}_rgb"].dtype == np.uint8
    if "depth" in images:
        depth = obs[f"{names[0]}_depth"]
        assert depth.dtype == np.float32 and depth.shape == (128, 128)
        assert depth.max() > 0.1
    env.close()


def test_the_front_camera_sees_the_cup_and_the_table():
    env = tabletop.PhysicsEnv("3x1", observation="cameras", images=["segmentation"])
    obs, _ = env.reset(seed=0)
    ids = np.unique(obs["front_segmentation"])
    # 0 background, 1 table, 2 cup, 3 sponge, then links.
    assert {1, 2, 3} <= set(ids.tolist())
    assert ids.max() >= 4, "the arm is in view"


def test_rgb_array_equals_the_observed_frame():
    env = tabletop.PhysicsEnv(
        "3x1", observation="cameras", cameras=["front"], images=["rgb"], render_mode="rgb_array"
    )
    obs, info = env.reset(seed=3)
    np.testing.assert_array_equal(env.render(), obs["front_rgb"])
    obs, *_ = env.step(int(np.flatnonzero(info["action_mask"])[0]))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (128, 128, 3)
    np.testing.assert_array_equal(frame, obs["front_rgb"])


def test_the_grid_env_draws_the_physics_start_state():
    grid = tabletop.GridEnv("3x1", render_mode="rgb_array")
    physics = tabletop.PhysicsEnv("3x1", render_mode="rgb_array")
    grid.reset(seed=0)
    physics.reset(seed=0)
    np.testing.assert_array_equal(grid.render(), physics.render())
    # The grid's picture follows its state: the sponge, picked up, hangs from the tool.
    before = grid.render()
    _, _, _, _, info = grid.step(0)
    assert info["effect"] == "picked_sponge"
    assert not np.array_equal(before, grid.render())


def test_record_video_films_both_envs(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    for name, env in [
        ("grid", gym.make("tabletop/Grid-3x1-v0", render_mode="rgb_array")),
        ("physics", gym.make("tabletop/Physics-3x1-v0", render_mode="rgb_array", max_episode_steps=4)),
    ]:
        folder = tmp_path / name
        env = RecordVideo(env, video_folder=str(folder), episode_trigger=lambda e: True)
        obs, info = env.reset(seed=0)
        for _ in range(4):
            obs, reward, terminated, truncated, info = env.step(int(np.flatnonzero(info["action_mask"])[0]))
            if terminated or truncated:
                break
        env.close()
        videos = list(folder.glob("*.mp4"))
        assert videos and videos[0].stat().st_size > 1000, videos


def test_frames_are_the_same_on_any_number_of_threads():
    frames = []
    for threads in (1, 2):
        env = tabletop.PhysicsEnv(
            "3x1", observation="cameras", images=["rgb", "depth", "segmentation"], camera_threads=threads
        )
        obs, info = env.reset(seed=5)
        obs, *_ = env.step(4)
        frames.append(obs)
    for key in frames[0]:
        np.testing.assert_array_equal(frames[0][key], frames[1][key])


def _same(a, b):
    if isinstance(a, dict):
        assert set(a) == set(b)
        for k in a:
            np.testing.assert_array_equal(np.asarray(a[k]), np.asarray(b[k]), err_msg=k)
    else:
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_the_physics_vector_env_equals_single_envs():
    n, steps = 2, 14
    kwargs = dict(observation="cameras", cameras=["front"], images=["rgb", "depth"], max_episode_steps=5)
    vector = tabletop.PhysicsVectorEnv(n, "3x1", **kwargs)
    singles = [tabletop.PhysicsEnv("3x1", **kwargs) for _ in range(n)]
    assert vector.threads == min(n, __import__("os").cpu_count())
    obs, info = vector.reset(seed=11)
    single = [e.reset(seed=11 + i) for i, e in enumerate(singles)]
    for i in range(n):
        _same({k: v[i] for k, v in obs.items()}, single[i][0])
        np.testing.assert_array_equal(info["action_mask"][i], single[i][1]["action_mask"])
    rng = np.random.default_rng(0)
    ended = [False] * n
    resets = 0
    for _ in range(steps):
        actions = np.array([rng.choice(np.flatnonzero(m)) for m in info["action_mask"]])
        obs, rewards, terminated, truncated, info = vector.step(actions)
        for i, env in enumerate(singles):
            if ended[i]:
                o, inf = env.reset()
                r, te, tr = 0.0, False, False
                resets += 1
            else:
                o, r, te, tr, inf = env.step(int(actions[i]))
            ended[i] = te or tr
            _same({k: v[i] for k, v in obs.items()}, o)
            assert (rewards[i], terminated[i], truncated[i]) == (r, te, tr)
            np.testing.assert_array_equal(info["action_mask"][i], inf["action_mask"])
    assert resets >= 2, "the episodes ended and were reset on the way"


def test_make_vec_gives_the_physics_vector_env():
    envs = gym.make_vec("tabletop/Physics-3x1-v0", 2, vectorization_mode="vector_entry_point")
    assert isinstance(envs.unwrapped, tabletop.PhysicsVectorEnv)
    obs, info = envs.reset(seed=0)
    assert obs.shape == (2,)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: tabletop.PhysicsEnv("3x1", observation="pixels"), "observation `pixels` is unknown"),
        (lambda: tabletop.GridEnv("3x1", observation="cameras"), "needs the physics backend"),
        (lambda: tabletop.PhysicsEnv("3x1", observation="cameras", cameras=["top"]), "camera `top` is unknown"),
        (lambda: tabletop.PhysicsEnv("3x1", observation="cameras", images=["normals"]), "image `normals` is unknown"),
        (lambda: tabletop.PhysicsEnv("3x1", observation="cameras", images=[]), "images is empty"),
        (lambda: tabletop.PhysicsEnv("3x1", observation="cameras", camera_threads=0), "camera_threads 0"),
        (lambda: tabletop.PhysicsEnv("3x1", render_mode="video"), "render_mode 'video' is unknown"),
        (lambda: tabletop.PhysicsEnv("3x1", render_mode="rgb_array", render_camera="top"), "render_camera"),
        (lambda: tabletop.PhysicsEnv("3x1", cameras=["front"]), "pass observation='cameras'"),
        (lambda: tabletop.PhysicsVectorEnv(2, "3x1", observation="cameras", cameras=["x"]), "camera `x` is unknown"),
    ],
)
def test_bad_camera_options_are_refused_naming_them(make, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace("'", "'")):
        make()


def test_a_scene_camera_with_bad_numbers_is_refused(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(
        '[table]\nwidth = 3\nheight = 1\n[[physics.camera]]\nname = "top"\n'
        "eye = [0.45, 0, 1]\ntarget = [0.45, 0, 0]\nup = [1, 0, 0]\nfov_degrees = 200\n"
    )
    with pytest.raises(ValueError, match=r"physics.camera\[0\] \(`top`\).fov_degrees = 200: expected degrees in \(0, 180\)"):
        tabletop.PhysicsEnv(str(scene))
    scene.write_text(scene.read_text().replace("fov_degrees = 200", 'link = "elbow"'))
    with pytest.raises(ValueError, match=r"physics.camera\[0\].link"):
        tabletop.PhysicsEnv(str(scene))
