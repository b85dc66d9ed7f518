#!/usr/bin/env bash
# Remakes the compressed glTF test files of tests/compressed.rs from the
# bundled models, with @gltf-transform/cli 4.5.1 (npm; it brings Draco's and
# meshoptimizer's encoders and, for `resize`, sharp):
#
#   mkdir -p /tmp/gt && (cd /tmp/gt && npm install @gltf-transform/cli@4.5.1)
#   bash tests/data/make/compressed.sh [path/to/gltf-transform]
#
# Draco (`draco`), meshopt (`meshopt`: meshopt compression over
# KHR_mesh_quantization), KHR_mesh_quantization alone (`quantize`) and the
# whole pipeline (`optimize`: weld, simplify, resample, meshopt), all at
# their default options. CesiumMan's and Fox's textures are first shrunk to
# 4 x 4 pixels (futurist reads no image), which keeps the files small; the
# geometry and the animation are the originals'. The quantized Fox and
# BoxAnimated are made from the models as they are.
set -euo pipefail
data="$(cd "$(dirname "$0")/.." && pwd)"
gt="${1:-/tmp/gt/node_modules/.bin/gltf-transform}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
run() { "$gt" "$@" >/dev/null; }

run resize "$data/CesiumMan/CesiumMan.glb" "$tmp/CesiumMan.glb" --width 4 --height 4
run resize "$data/Fox/Fox.glb" "$tmp/Fox.glb" --width 4 --height 4
cp "$data/AnimatedMorphCube/AnimatedMorphCube.glb" "$tmp/AnimatedMorphCube.glb"

for model in CesiumMan Fox AnimatedMorphCube; do
    run draco "$tmp/$model.glb" "$data/$model/$model-draco.glb"
    run meshopt "$tmp/$model.glb" "$data/$model/$model-meshopt.glb"
done
run quantize "$tmp/CesiumMan.glb" "$data/CesiumMan/CesiumMan-quantized.glb"
run optimize "$tmp/CesiumMan.glb" "$data/CesiumMan/CesiumMan-optimized.glb"
run quantize "$data/Fox/Fox.glb" "$data/Fox/Fox-quantized.glb"
run quantize "$data/BoxAnimated/BoxAnimated.glb" "$data/BoxAnimated/BoxAnimated-quantized.glb"

cd "$data"
sha256sum CesiumMan/CesiumMan-*.glb Fox/Fox-*.glb AnimatedMorphCube/AnimatedMorphCube-*.glb \
    BoxAnimated/BoxAnimated-quantized.glb
