#!/bin/sh
# Judges the validator corpus (tests/validator/mutations.rs) with the Khronos
# glTF-Validator and writes tests/data/validator/verdicts.tsv, which
# tests/validator.rs reads. Needs cargo, node and npm (the npm registry).
# GLTF_VALIDATOR_DIR: a folder whose node_modules already holds
# gltf-validator, to skip the install.
set -eu
cd "$(dirname "$0")/../../.."
version=2.0.0-dev.3.10
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
npm_dir=${GLTF_VALIDATOR_DIR:-$work/npm}
if [ ! -d "$npm_dir/node_modules/gltf-validator" ]; then
    npm install --silent --no-save --prefix "$npm_dir" "gltf-validator@$version" >/dev/null
fi
FUTURIST_VALIDATOR_CORPUS="$work/corpus" \
    cargo test --release --quiet --test validator -- --exact write_corpus >/dev/null
# The judging script resolves gltf-validator from its own folder.
cp tests/data/make/validator.mjs "$npm_dir/futurist-validator.mjs"
node "$npm_dir/futurist-validator.mjs" "$work/corpus" >"$work/verdicts.tsv"
rm -f "$npm_dir/futurist-validator.mjs"
mkdir -p tests/data/validator
mv "$work/verdicts.tsv" tests/data/validator/verdicts.tsv
echo "wrote tests/data/validator/verdicts.tsv ($(grep -vc '^#' tests/data/validator/verdicts.tsv) files)"
