#!/usr/bin/env bash
# The tests: the Rust workspace, then the Python package built from this checkout and its
# pytest suite. Everything builds in the release profile, the one the main job uses, so that a
# fresh machine builds each dependency once (see the README).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --workspace --release
# The API docs build without a warning (a link to a private item, say); in the release profile
# they reuse the dependencies the tests built.
RUSTDOCFLAGS="-D warnings" cargo doc --release --workspace --no-deps --quiet
# The vendored rapier's own multibody tests, on its patch (its kernels and LU among them), and
# the patch's hull bounds against parry's; the whole of rapier's suite is `cargo test --release
# --manifest-path vendor/rapier3d/Cargo.toml --features enhanced-determinism` (minutes more: see
# the guide's physics chapter).
cargo test --release --locked --manifest-path vendor/rapier3d/Cargo.toml \
    --features enhanced-determinism --lib -- multibody shape_aabb
venv="${TABLETOP_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/tabletop/venv}"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "./python[test,ray]"
"$venv/bin/python" -m pytest -q python/tests
