"""`tabletop.train`: the CLI's learner from Python, its records those of `episodes.csv`."""

import csv

import pytest

import tabletop


def test_train_returns_the_records_and_the_run_folder(tmp_path, cli):
    result = tabletop.train("3x1", out=tmp_path / "py", affordances="oracle", episodes=200, seed=4)
    assert len(result.records) == 200
    assert (result.path / "summary.json").exists() and (result.path / "q.bin").exists()
    assert result.summary["training"]["episodes"] == 200
    rows = list(csv.DictReader(open(result.path / "episodes.csv")))
    assert [int(r["steps"]) for r in rows] == [r["steps"] for r in result.records]
    # The same run from the command line writes the same episodes.
    cli("train", "--scene", "scenes/3x1.toml", "--affordances", "oracle", "--episodes", "200",
        "--seed", "4", "--out", str(tmp_path / "cli"))
    assert (tmp_path / "cli" / "episodes.csv").read_text() == (result.path / "episodes.csv").read_text()


def test_the_best_method_learns_5x1(tmp_path):
    result = tabletop.train("5x1", out=tmp_path / "best", affordances="oracle", best=True, seed=1)
    assert result.summary["evaluation"]["returns"]["mean"] >= 0.7


def test_settling_is_the_command_lines(tmp_path, cli):
    args = dict(affordances="oracle", best=True, settle=150.0, seed=2)
    result = tabletop.train("5x1", out=tmp_path / "settled", **args)
    cli("train", "--scene", "scenes/5x1.toml", "--affordances", "oracle", "--best", "--settle", "150",
        "--seed", "2", "--out", str(tmp_path / "cli"))
    assert (tmp_path / "cli" / "episodes.csv").read_text() == (result.path / "episodes.csv").read_text()
    assert "settle = 150" in (result.path / "config.toml").read_text()
    with pytest.raises(ValueError, match="needs exploration = guided"):
        tabletop.train("3x1", out=tmp_path / "bad", settle=10.0)


def test_failures_by_objects_is_the_command_lines(tmp_path, cli):
    args = dict(affordances="oracle", best=True, failures_by_objects=True, objects_model=True, seed=3,
                episodes=200)
    result = tabletop.train("3x1", out=tmp_path / "objects", **args)
    cli("train", "--scene", "scenes/3x1.toml", "--affordances", "oracle", "--best",
        "--failures-by-objects", "--objects-model", "--seed", "3", "--episodes", "200",
        "--out", str(tmp_path / "cli"))
    assert (tmp_path / "cli" / "episodes.csv").read_text() == (result.path / "episodes.csv").read_text()
    config = (result.path / "config.toml").read_text()
    assert "failures_by_objects = true" in config and "objects_model = true" in config
    with pytest.raises(ValueError, match="needs affordances = model:FILE"):
        tabletop.train("3x1", out=tmp_path / "bad", affordances="oracle", best=True, caution=0.05)


def test_online_every_is_for_an_online_source_only(tmp_path):
    with pytest.raises(ValueError, match="online_every = 5 is the cadence of an online learner"):
        tabletop.train("3x1", out=tmp_path / "bad", affordances="oracle", online_every=5)
    with pytest.raises(ValueError, match="online_every = 0: expected a whole number of steps"):
        tabletop.train("3x1", out=tmp_path / "bad", affordances="online", online_every=0)


def test_a_finished_run_is_not_replaced_without_force(tmp_path):
    tabletop.train("3x1", out=tmp_path / "r", episodes=5)
    with pytest.raises(ValueError, match="already holds a run"):
        tabletop.train("3x1", out=tmp_path / "r", episodes=5)
    tabletop.train("3x1", out=tmp_path / "r", episodes=6, force=True)
    with pytest.raises(ValueError, match="nothing to resume"):
        tabletop.train(out=tmp_path / "r", resume=True)
