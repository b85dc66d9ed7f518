#!/bin/sh
# Makes the README's pictures of the three preview styles: CesiumMan x 12
# (bundled, CC-BY 4.0, see tests/data/CesiumMan) opaque, see-through and
# with edges. Run from the repository's root after `cargo build --release`.
set -eu
futurist=${FUTURIST:-target/release/futurist}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for style in opaque see-through edges; do
    "$futurist" --quiet sculpt tests/data/CesiumMan/CesiumMan.glb -o "$out/walk-12.stl" \
        --count 12 --size 120 --preview "docs/walk-12-$style.png" --preview-style "$style"
done
