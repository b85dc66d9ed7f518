# futurist in a container: a Debian 12 build stage, a slim Debian 12 runtime.
#
#   docker build -t futurist .
#   docker run --rm -v "$PWD:/data" futurist futurist demo --out /data/futurist-demo
#   docker run --rm -v "$PWD:/data" futurist futurist batch jobs.toml --resume --shard 1/4
#
# The runtime image holds the binary and the shared libraries it links only:
# OpenVDB's (libopenvdb10.0 brings TBB, Imath, Blosc, Boost.Iostreams and
# log4cplus) and Draco's.

# Build: Debian 12 (bookworm) with Rust; the README's apt line without
# chromium, slurm-wlm and munge, which only tests need.
FROM rust:1.95-bookworm AS build
RUN apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y g++ libopenvdb-dev libboost-dev libtbb-dev libimath-dev libblosc-dev libdraco-dev \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY Cargo.toml Cargo.lock build.rs ./
COPY .cargo .cargo
COPY cpp cpp
COPY src src
COPY benches benches
# The binary embeds CesiumMan (for `futurist demo`) from tests/data.
COPY tests/data/CesiumMan tests/data/CesiumMan
RUN cargo build --release --locked --bin futurist \
    && strip target/release/futurist

# Runtime: only what the binary links.
FROM debian:12-slim
RUN apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends libopenvdb10.0 libtbb12 libimath-3-1-29 libblosc1 libdraco7 \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/target/release/futurist /usr/local/bin/futurist
COPY --from=build /src/tests/data/CesiumMan/LICENSE.md /usr/share/doc/futurist/CesiumMan-LICENSE.md
WORKDIR /data
CMD ["futurist", "--help"]
