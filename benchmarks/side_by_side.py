"""Two builds of tabletop measured side by side: physics steps/s with the arm moving and grid
actions/s in the primitives, on the shipped arm and the Panda, interleaved (each case run by
one build, then the other, `--repeats` times; the best of each kept, since this machine's
drift only ever slows a run down).

    python benchmarks/side_by_side.py --before OLD/tabletop --after target/release/tabletop [--json]
        [--before-root OLD] [--only primitives]

`--before-root` is the before build's checkout: it reads its own scene files from there (a
change may change a scene too). `--only` keeps the cases whose label contains it.

With `--json`, what `tabletop docs tables` writes the guide's side-by-side table from
(generator `side-by-side`).
"""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = [
    # (label, bench, scene, JSON field of the rate, unit)
    ("shipped arm, arm moving", "physics", "scenes/3x1.toml", "arm moving", "physics steps/s"),
    ("Panda, arm moving", "physics", "scenes/panda-2x2.toml", "arm moving", "physics steps/s"),
    ("shipped arm, primitives", "primitives", "scenes/3x1.toml", None, "grid actions/s"),
    ("Panda, primitives", "primitives", "scenes/panda-2x2.toml", None, "grid actions/s"),
]


def rate(binary: str, root: Path, bench: str, scene: str, case: str | None, seconds: float) -> float:
    out = subprocess.run(
        [binary, "bench", bench, "--scene", str(root / scene), "--seconds", str(seconds), "--json"],
        check=True, capture_output=True, text=True, cwd=root,
    ).stdout
    report = json.loads(out)
    if case is None:
        return report["actions_per_second"]
    return next(c for c in report["cases"] if c["case"] == case)["steps_per_second"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True)
    parser.add_argument("--after", required=True)
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--before-root", type=Path, default=ROOT)
    parser.add_argument("--only", default="")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = []
    for label, bench, scene, case, unit in CASES:
        if args.only not in label:
            continue
        before, after = [], []
        for _ in range(args.repeats):
            before.append(rate(args.before, args.before_root.resolve(), bench, scene, case, args.seconds))
            after.append(rate(args.after, ROOT, bench, scene, case, args.seconds))
        rows.append({
            "case": label, "unit": unit, "before": max(before), "after": max(after),
            "ratio": max(after) / max(before), "repeats": args.repeats,
        })
    result = {"seconds": args.seconds, "rows": rows}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for r in rows:
            print(f"{r['case']}: {r['before']:,.0f} → {r['after']:,.0f} {r['unit']} ({r['ratio']:.2f}×)")


if __name__ == "__main__":
    main()
