"""The physics backend from Python: the GIL released while the arm moves, rerun recordings."""

import os
import threading
import time

import gymnasium as gym
import numpy as np
import pytest

import tabletop


def test_physics_agrees_with_the_grid_on_a_masked_random_walk():
    physics = gym.make("tabletop/Physics-3x1-v0")
    grid = gym.make("tabletop/Grid-3x1-v0")
    rng = np.random.default_rng(0)
    p_obs, p_info = physics.reset(seed=0)
    g_obs, _ = grid.reset(seed=0)
    for _ in range(12):
        a = int(rng.choice(np.flatnonzero(p_info["action_mask"])))
        p_obs, p_r, p_te, p_tr, p_info = physics.step(a)
        g_obs, g_r, g_te, g_tr, _ = grid.step(a)
        assert (p_obs, p_r, p_te) == (g_obs, g_r, g_te)
        if p_te or p_tr:
            break


def test_the_gil_is_released_while_the_arm_moves():
    env = tabletop.PhysicsEnv("3x1")
    env.reset(seed=0)
    ticks = []
    steps = []
    done = threading.Event()

    def move():
        for action in [0, 2] + [4, 3] * 5:  # pick up the sponge, clean, go right and left
            start = time.perf_counter()
            env.step(action)
            steps.append((start, time.perf_counter()))
        done.set()

    worker = threading.Thread(target=move)
    worker.start()
    while not done.is_set():
        ticks.append(time.perf_counter())
    worker.join()
    # Had a step held the GIL, this thread could not have run while it did.
    inside = [t for t in ticks if any(start < t < end for start, end in steps)]
    assert len(inside) > 100


def test_render_mode_rerun_saves_a_recording(tmp_path):
    path = tmp_path / "episode.rrd"
    env = gym.make("tabletop/Physics-3x1-v0", render_mode="rerun", rerun=str(path))
    env.reset(seed=0)
    for action in (0, 4, 1):
        env.step(action)
    env.close()
    assert path.exists() and path.stat().st_size > 1000
    env.close()  # closing again does nothing


def test_a_recording_that_cannot_be_written_fails_on_close():
    # /dev/full takes the file open and fails every write with "No space left on device".
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    env = gym.make("tabletop/Physics-3x1-v0", render_mode="rerun", rerun="/dev/full")
    env.reset(seed=0)
    for action in (0, 4, 1):
        env.step(action)
    with pytest.raises(OSError, match="No space left on device"):
        env.close()
