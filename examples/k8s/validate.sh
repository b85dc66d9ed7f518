#!/usr/bin/env bash
# Validates the Kubernetes manifests here against the Kubernetes API's
# schema (strict: unknown fields are errors), with `kubernetes-validate`
# from PyPI (it carries the schemas; no cluster needed). Run by hand:
#
#   bash examples/k8s/validate.sh            # in a venv under /tmp
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
venv=${VENV:-/tmp/futurist-k8s-validate}
[ -x "$venv/bin/kubernetes-validate" ] || {
    python3 -m venv "$venv" && "$venv/bin/pip" install -q kubernetes-validate==1.37.0
}
"$venv/bin/kubernetes-validate" --strict "$here"/*.yaml
