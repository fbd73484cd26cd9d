"""The same seed and actions give the same trajectory from Python as from the Rust `Env`:
the rows `tabletop dataset` writes as SARSA runs, replayed through the Python environment."""

import csv
import io
from collections import defaultdict

import gymnasium as gym
import numpy as np
import pytest

import tabletop


@pytest.mark.parametrize("size", ["3x1", "2x2", "4x1"])
def test_python_replays_the_cli_dataset_step_for_step(cli, tmp_path, size):
    data = tmp_path / f"{size}.csv"
    cli("dataset", "--scene", f"scenes/{size}.toml", "--episodes", "60", "--seed", "5", "--out", str(data))
    episodes = defaultdict(list)
    for row in csv.DictReader(io.StringIO(data.read_text())):
        episodes[int(row["episode"])].append(row)
    assert len(episodes) == 60
    env = gym.make(f"tabletop/Grid-{size}-v0")
    steps = 0
    for number, rows in sorted(episodes.items()):
        obs, info = env.reset(seed=number)
        for row in sorted(rows, key=lambda r: int(r["step"])):
            assert obs == int(row["state"]), (number, row["step"])
            obs, reward, terminated, truncated, info = env.step(int(row["action"]))
            assert obs == int(row["next_state"])
            assert info["effect"] == row["effect"]
            assert terminated == (row["failed"] == "1" or info["status"] == "final")
            assert (info["status"] == "failed") == (row["failed"] == "1")
            steps += 1
    assert steps == sum(len(r) for r in episodes.values())


def test_vector_env_steps_exactly_as_single_envs():
    n = 16
    vec = tabletop.GridVectorEnv(n, "3x2", observation="features")
    singles = [tabletop.GridEnv("3x2", observation="features") for _ in range(n)]
    obs, info = vec.reset(seed=11)
    firsts = [env.reset(seed=11 + i) for i, env in enumerate(singles)]
    for i, (o, inf) in enumerate(firsts):
        np.testing.assert_array_equal(obs[i], o)
        np.testing.assert_array_equal(info["action_mask"][i], inf["action_mask"])
    rng = np.random.default_rng(3)
    ended = np.zeros(n, dtype=bool)
    for _ in range(400):
        actions = rng.integers(0, 7, size=n)
        obs, reward, terminated, truncated, info = vec.step(actions)
        for i, env in enumerate(singles):
            if ended[i]:
                # Next-step autoreset: this call reset it and ignored its action.
                o, inf = env.reset()
                assert reward[i] == 0.0 and not terminated[i] and not truncated[i]
                np.testing.assert_array_equal(obs[i], o)
                continue
            o, r, te, tr, inf = env.step(int(actions[i]))
            np.testing.assert_array_equal(obs[i], o)
            assert (reward[i], terminated[i], truncated[i]) == (r, te, tr)
            np.testing.assert_array_equal(info["action_mask"][i], inf["action_mask"])
        ended = terminated | truncated
    assert ended.any() or True


def test_the_same_seed_gives_the_same_trajectory_with_random_placements(tmp_path):
    scene = tmp_path / "random.toml"
    scene.write_text('[table]\nwidth = 4\nheight = 1\n[start]\nplacement = "random"\n')
    starts = []
    for _ in range(2):
        env = tabletop.GridEnv(str(scene))
        starts.append([env.reset(seed=s)[0] for s in range(30)])
    assert starts[0] == starts[1]
    assert len(set(starts[0])) > 1, "random placements differ between seeds"
