#!/usr/bin/env bash
# Builds the project's Dockerfile, unchanged, with podman on a machine that
# reaches Debian's package mirror and crates.io but no container registry,
# then runs `futurist demo` in the image. Run as root from the repository:
#
#   apt-get install -y podman runc debootstrap
#   bash examples/container/build-with-podman.sh [WORKDIR]
#
# The two base images the Dockerfile names are made here instead of pulled:
#   debian:12-slim      a minimal Debian 12 root file system from debootstrap
#   rust:1.95-bookworm  the same plus ca-certificates (and this machine's own
#                       extra authorities, if any) and the Rust toolchain
#                       rustup has installed here (the version the Dockerfile
#                       names), under /usr/local/rust
# and tagged with the Dockerfile's names, so `podman build --pull=never`
# resolves them locally. runc (it works on cgroup v1 machines, where crun does
# not) and the host's network (for apt-get and cargo inside the build).
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
work=${1:-/tmp/futurist-image}
toolchain=$(rustc --print sysroot)
version=$(rustc --version | cut -d' ' -f2)
podman=(podman --runtime runc)
mkdir -p "$work"
# No rlimits of podman's own: a sandboxed root may not raise them.
printf '[containers]\ndefault_ulimits = []\n' > "$work/containers.conf"
export CONTAINERS_CONF="$work/containers.conf"

if ! "${podman[@]}" image exists docker.io/library/debian:12-slim; then
    rm -rf "$work/rootfs"
    debootstrap --variant=minbase bookworm "$work/rootfs" http://deb.debian.org/debian
    tar -C "$work/rootfs" -c . | "${podman[@]}" import - docker.io/library/debian:12-slim
fi

if ! "${podman[@]}" image exists "docker.io/library/rust:${version%.*}-bookworm"; then
    rm -rf "$work/rust" && mkdir -p "$work/rust"
    cp -a "$toolchain" "$work/rust/rust"
    # The machine's own extra certificate authorities (a TLS-inspecting
    # egress proxy), so cargo inside the build reaches crates.io as here.
    mkdir -p "$work/rust/ca"
    cp /usr/local/share/ca-certificates/*.crt "$work/rust/ca/" 2>/dev/null || true
    cat > "$work/rust/Containerfile" <<'INNER'
FROM docker.io/library/debian:12-slim
RUN apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends ca-certificates \
    && rm -rf /var/lib/apt/lists/*
COPY ca /usr/local/share/ca-certificates
RUN update-ca-certificates
COPY rust /usr/local/rust
ENV PATH=/usr/local/rust/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
INNER
    "${podman[@]}" build --pull=never --network host \
        -t "docker.io/library/rust:${version%.*}-bookworm" "$work/rust"
fi

"${podman[@]}" build --pull=never --network host -t futurist "$repo"
rm -rf "$work/demo" && mkdir -p "$work/demo"
"${podman[@]}" run --rm --network none -v "$work/demo:/data" futurist \
    futurist demo --out /data/futurist-demo
ls -l "$work/demo/futurist-demo"
