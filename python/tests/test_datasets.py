"""A physical dataset read from Python with numpy alone: its rows and the frames each action
was chosen from, and a camera model refused as an env's mask source with why."""

import numpy as np
import pytest

import tabletop


@pytest.fixture(scope="module")
def physical(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("physical") / "data"
    cli("dataset", "--backend", "physics", "--scene", "scenes/3x1-varied.toml", "--episodes", "4",
        "--max-steps", "10", "--cameras", "front,wrist", "--camera-size", "24", "--images", "rgb,depth,segmentation",
        "--seed", "2", "--out", str(out))
    return out


def test_a_physical_dataset_loads_with_every_rows_frames(physical):
    data = tabletop.load_dataset(physical)
    rows = len(data.rows)
    assert rows > 4
    assert [c["name"] for c in data.cameras] == ["front", "wrist"]
    assert data.segments[:4] == ["background", "table", "cup", "sponge"]
    assert data.frames["front.rgb"].shape == (rows, 24, 24, 3) and data.frames["front.rgb"].dtype == np.uint8
    assert data.frames["front.depth"].shape == (rows, 24, 24) and data.frames["front.depth"].dtype == np.float32
    assert data.frames["wrist.segmentation"].dtype == np.uint16
    # The front camera sees the table in every frame, at a depth inside its range.
    assert (data.frames["front.segmentation"] == 1).any(axis=(1, 2)).all()
    depth = data.frames["front.depth"]
    assert ((depth > 0) & (depth < data.cameras[0]["config"]["far"])).any()
    failed, rules = data.column("failed", int), data.column("rules_failed", int)
    assert set(failed) <= {0, 1} and set(rules) <= {0, 1}
    assert len(set(data.column("cup_dx"))) > 1, "a draw per episode"
    with pytest.raises(KeyError, match="no column 'nope'"):
        data.column("nope")


def test_a_folder_that_is_not_a_dataset_is_refused(tmp_path):
    with pytest.raises(ValueError, match="not a physical dataset"):
        tabletop.load_dataset(tmp_path)


def test_a_camera_model_is_refused_as_an_envs_mask_source(cli, physical, tmp_path):
    model = tmp_path / "cnn.safetensors"
    cli("affordances", "train", "--model", "cnn", "--data", str(physical), "--steps", "5", "--out", str(model))
    with pytest.raises(ValueError, match="is a camera model"):
        tabletop.GridEnv("3x1", affordances=f"model:{model}")
