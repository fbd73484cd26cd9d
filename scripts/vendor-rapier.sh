#!/usr/bin/env bash
# vendor/rapier3d is a released rapier3d with vendor/rapier3d.patch applied: the multibody
# made faster, computing the same physics to the bit (tests/physics_digest.rs checks it), and
# an opt-in explicit treatment of its velocity-dependent forces (`set_implicit_coriolis`). The
# root Cargo.toml puts it in place of the crates.io one through [patch.crates-io].
#
#   scripts/vendor-rapier.sh diff             # vendor/rapier3d.patch := vendor/rapier3d against its release
#   scripts/vendor-rapier.sh apply [VERSION]  # vendor/rapier3d := rapier3d VERSION + the patch
#   scripts/vendor-rapier.sh check-2d         # the patch on rapier2d: its multibody tests, and
#                                             # the same 2-D digest as the released rapier2d
#
# For a new release: `apply VERSION` (patch(1) names each hunk that no longer fits), fix those,
# `diff`, set the workspace's rapier3d requirement to match, then `cargo test --workspace` and
# rapier's own multibody tests:
#   cargo test --release --manifest-path vendor/rapier3d/Cargo.toml --features enhanced-determinism multibody
set -euo pipefail
cd "$(dirname "$0")/.."

# The folder cargo unpacks CRATE (rapier3d by default) VERSION into, fetched from crates.io if
# need be.
release() {
    local version=$1 name=${2:-rapier3d} tmp
    tmp=$(mktemp -d)
    mkdir -p "$tmp/src"
    touch "$tmp/src/lib.rs"
    printf '[package]\nname = "fetch-rapier"\nversion = "0.0.0"\nedition = "2021"\n\n[dependencies]\n%s = "=%s"\n' \
        "$name" "$version" >"$tmp/Cargo.toml"
    (cd "$tmp" && cargo fetch --quiet)
    rm -rf "$tmp"
    local dir
    dir=$(ls -d "${CARGO_HOME:-$HOME/.cargo}"/registry/src/*/"$name"-"$version" | head -1)
    [ -d "$dir" ] || { echo "$name $version: not found after cargo fetch" >&2; exit 1; }
    echo "$dir"
}

vendored_version() {
    sed -n 's/^version = "\(.*\)"$/\1/p' vendor/rapier3d/Cargo.toml | head -1
}

case "${1:-}" in
    diff)
        orig=$(release "$(vendored_version)")
        tmp=$(mktemp -d)
        ln -s "$orig" "$tmp/a"
        ln -s "$PWD/vendor/rapier3d" "$tmp/b"
        # Without the files' times, so that the patch changes only with the code.
        (cd "$tmp" && diff -ruN --exclude=Cargo.lock --exclude=.cargo-ok --exclude=target a b) |
            sed -E 's/^((---|\+\+\+) [^\t]*)\t.*$/\1/' >vendor/rapier3d.patch.tmp || true
        rm -rf "$tmp"
        mv vendor/rapier3d.patch.tmp vendor/rapier3d.patch
        echo "vendor/rapier3d.patch: $(grep -c '^+++ ' vendor/rapier3d.patch) files against rapier3d $(vendored_version)"
        ;;
    apply)
        version=${2:-$(vendored_version)}
        orig=$(release "$version")
        tmp=$(mktemp -d)
        cp -r "$orig" "$tmp/rapier3d"
        # The release's own Cargo.lock is kept: its tests run on the versions it was released with.
        rm -f "$tmp/rapier3d/.cargo-ok"
        (cd "$tmp/rapier3d" && patch --quiet -p1 --no-backup-if-mismatch <"$OLDPWD/vendor/rapier3d.patch")
        rm -rf vendor/rapier3d
        mv "$tmp/rapier3d" vendor/rapier3d
        rm -rf "$tmp"
        echo "vendor/rapier3d: rapier3d $version with vendor/rapier3d.patch"
        ;;
    check-2d)
        # rapier2d is built from the same sources as rapier3d, with the dim2 feature: the patch
        # must build there, pass its multibody tests and step the same physics.
        version=$(vendored_version)
        orig=$(release "$version" rapier2d)
        tmp=$(mktemp -d)
        cp -r "$orig" "$tmp/rapier2d"
        rm -f "$tmp/rapier2d/.cargo-ok"
        (cd "$tmp/rapier2d" && patch --quiet -p1 --no-backup-if-mismatch <"$OLDPWD/vendor/rapier3d.patch")
        target="${CARGO_TARGET_DIR:-$PWD/target}/rapier2d-check"
        CARGO_TARGET_DIR="$target" cargo test --release --locked --quiet \
            --manifest-path "$tmp/rapier2d/Cargo.toml" --features enhanced-determinism --lib multibody
        digest() {
            CARGO_TARGET_DIR="$target" cargo run --release --quiet \
                --manifest-path scripts/rapier2d-digest/Cargo.toml "$@"
        }
        released=$(digest)
        patched=$(digest --config "patch.crates-io.rapier2d.path=\"$tmp/rapier2d\"")
        rm -rf "$tmp"
        echo "rapier2d $version as released: $released"
        echo "rapier2d $version, patched:    $patched"
        [ "$released" = "$patched" ] || { echo "the patch changes rapier2d's physics" >&2; exit 1; }
        ;;
    *)
        sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'
        exit 2
        ;;
esac
