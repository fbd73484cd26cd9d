#!/usr/bin/env bash
# The tests: the Rust workspace, then the Python package built from this checkout and its
# pytest suite. Everything builds in the release profile, the one the main job uses, so that a
# fresh machine builds each dependency once (see the README).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --workspace --release
venv="${TABLETOP_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/tabletop/venv}"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "./python[test,ray]"
"$venv/bin/python" -m pytest -q python/tests
