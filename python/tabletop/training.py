"""``tabletop.train``: the project's learner from Python, as ``tabletop train`` runs it."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Union

from tabletop import _core


@dataclass(frozen=True)
class TrainResult:
    """A finished run: its episodes (the rows of ``episodes.csv``), its ``summary.json``, and
    the folder holding ``config.toml``, ``q.bin``, ``curve.png`` and the rest."""

    records: list[dict[str, Any]]
    summary: dict[str, Any]
    path: Path

    @property
    def returns(self) -> list[float]:
        return [r["return"] for r in self.records]


def train(
    scene: Optional[Union[str, Path]] = None,
    out: Union[str, Path] = "runs/python",
    **options: Any,
) -> TrainResult:
    """Trains a run into ``out`` and returns its results.

    ``scene``: a shipped size such as ``"3x1"`` or a scene file. The options are the command
    line's, in Python spelling: ``backend``, ``affordances`` (``"none"``, ``"oracle"``,
    ``"model:FILE"``), ``accuracy``, ``oracle_noise``, ``mode``, ``lambda_``, ``planning``,
    ``exploration``, ``vote``, ``settle``, ``caution``, ``failures_by_objects``, ``objects_model``, ``online_every``, ``best``, ``alpha``, ``gamma``, ``epsilon``, ``episodes``,
    ``max_steps``, ``seed``, ``q_budget_mib``, ``eval_episodes``, ``checkpoint_every``,
    ``force``; ``resume=True``
    goes on with the unfinished run in ``out``. Ctrl-C saves the run and raises
    ``KeyboardInterrupt``.
    """
    if "lambda" in options:
        options["lambda_"] = options.pop("lambda")
    records, summary, path = _core.train(None if scene is None else str(scene), str(out), **options)
    return TrainResult(records=records, summary=json.loads(summary), path=Path(path))
