# syntax=docker/dockerfile:1
# The `rememnav` command line in a container (docs/distributed.md, "Container image"):
#
#   docker build -t rememnav:0.1.0 .
#   docker run --rm -v "$PWD/runs:/runs" rememnav:0.1.0 eval --limit 5 --out /runs/five
#
# The builder's Rust is the workspace's `rust-version` (Cargo.toml); tests/deploy.rs checks that
# they agree, and that the build names the binary and `--locked`.

ARG RUST_VERSION=1.95

FROM rust:${RUST_VERSION}-slim-bookworm AS builder
# git: crates/cli/build.rs records the revision in every run's config.json ("unknown" when the
# build context has no repository, e.g. a worktree or a source archive).
RUN apt-get update \
    && apt-get install -y --no-install-recommends git \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /src
# The whole workspace (.dockerignore leaves out build outputs and run directories): Cargo reads
# every member's manifest, the Python wheel's included, even to build one package.
COPY . .
# The registry and the target directory are BuildKit caches, so the binary is copied out of the
# target directory within the same step.
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked -p rememnav --bin rememnav \
    && cp target/release/rememnav /usr/local/bin/rememnav

FROM debian:bookworm-slim AS runtime
# ca-certificates: the VLM and RAM clients verify TLS against the system's roots.
RUN apt-get update \
    && apt-get install -y --no-install-recommends ca-certificates \
    && rm -rf /var/lib/apt/lists/*
# A fixed non-root uid, so that a Kubernetes `runAsUser`/`fsGroup` or a host volume can match it.
RUN groupadd --system --gid 10001 rememnav \
    && useradd --system --uid 10001 --gid rememnav --home-dir /runs --no-create-home \
       --shell /usr/sbin/nologin rememnav \
    && mkdir -p /runs \
    && chown rememnav:rememnav /runs
COPY --from=builder /usr/local/bin/rememnav /usr/local/bin/rememnav
USER 10001:10001
# Run directories go here: mount a volume (`-v …:/runs`, a PersistentVolumeClaim) and give
# `--out /runs/NAME`.
WORKDIR /runs
ENTRYPOINT ["rememnav"]
CMD ["--help"]
