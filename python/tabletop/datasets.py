"""Physical datasets, as ``tabletop dataset --backend physics --cameras`` writes them, read
with numpy alone.

A dataset is a folder: ``index.csv`` (one row per step: the paper's columns, then the physics'
``reason``, the rules' label ``rules_failed``, the episode's variation draw, and ``frame_file``
and ``frame``, where the row's camera frames are), ``frames-EEEEEE.safetensors`` shards (one
tensor per camera and image, ``<camera>.<image>``, the first axis the row: ``depth`` float32
``[rows, H, W]`` in metres, ``segmentation`` uint16 ``[rows, H, W]``, ``rgb`` uint8
``[rows, H, W, 3]``), ``collection.json`` and, once complete, ``dataset.json``. Any safetensors
reader opens a shard (``safetensors.numpy.load_file``); this module needs none.
"""

from __future__ import annotations

import csv
import json
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

_DTYPES = {"F32": np.float32, "U16": np.uint16, "U8": np.uint8}


def load_shard(path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """The tensors of a safetensors file as numpy arrays, and its metadata."""
    data = Path(path).read_bytes()
    if len(data) < 8:
        raise ValueError(f"{path}: not a safetensors file (shorter than its header length)")
    (length,) = struct.unpack("<Q", data[:8])
    try:
        header = json.loads(data[8 : 8 + length])
    except ValueError as e:
        raise ValueError(f"{path}: not a safetensors file ({e})") from None
    metadata = header.pop("__metadata__", {}) or {}
    start = 8 + length
    tensors = {}
    for name, t in header.items():
        dtype = _DTYPES.get(t["dtype"])
        if dtype is None:
            raise ValueError(f"{path}: tensor {name!r} is {t['dtype']}: expected one of {sorted(_DTYPES)}")
        lo, hi = t["data_offsets"]
        tensors[name] = np.frombuffer(data[start + lo : start + hi], dtype=np.dtype(dtype).newbyteorder("<")).reshape(t["shape"])
    return tensors, metadata


@dataclass
class PhysicalDataset:
    """A physical dataset in memory: ``rows`` (one dict of strings per ``index.csv`` row),
    ``cameras`` (``collection.json``), ``segments`` (the name of each segmentation id) and
    ``frames``: per ``<camera>.<image>``, the frames of every row stacked in row order."""

    rows: list[dict[str, str]]
    cameras: list[dict]
    segments: list[str]
    frames: dict[str, np.ndarray]

    def column(self, name: str, dtype=float) -> np.ndarray:
        """One column of ``index.csv`` as an array."""
        if self.rows and name not in self.rows[0]:
            raise KeyError(f"no column {name!r}: expected one of {', '.join(self.rows[0])}")
        return np.array([dtype(r[name]) for r in self.rows])


def load_dataset(path) -> PhysicalDataset:
    """Reads the physical dataset in folder ``path``: its index, and every shard it names."""
    folder = Path(path)
    index = folder / "index.csv"
    if not index.is_file():
        raise ValueError(f"{folder}: not a physical dataset (no index.csv): expected a folder written by `tabletop dataset --backend physics`")
    with index.open(newline="") as f:
        rows = list(csv.DictReader(f))
    collection = json.loads((folder / "collection.json").read_text())
    shards = []
    for row in rows:
        name = row.get("frame_file", "")
        if name and (not shards or shards[-1] != name):
            shards.append(name)
    parts: dict[str, list[np.ndarray]] = {}
    for name in shards:
        tensors, _ = load_shard(folder / name)
        for key, array in tensors.items():
            parts.setdefault(key, []).append(array)
    frames = {key: np.concatenate(arrays) for key, arrays in parts.items()}
    for key, array in frames.items():
        if len(array) != len(rows):
            raise ValueError(f"{folder}: {key} holds {len(array)} frames for {len(rows)} rows")
    return PhysicalDataset(rows=rows, cameras=collection["cameras"], segments=collection["segments"], frames=frames)
