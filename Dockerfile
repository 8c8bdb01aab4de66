# syntax=docker/dockerfile:1
# The craneplan command line in a container, for data generation on Kubernetes
# (scripts/k8s/generate-indexed-job.yaml) or any other container runner.
#
#   docker build --build-arg CRANEPLAN_GIT_REV=$(git rev-parse --short=12 HEAD) \
#       -t REGISTRY/craneplan:$(git rev-parse --short=12 HEAD) .
#   docker push REGISTRY/craneplan:$(git rev-parse --short=12 HEAD)
#   docker run --rm -v "$PWD/data:/data" REGISTRY/craneplan:TAG \
#       generate --scenario none --expert vpsto --count 100 --out /data/none-vpsto
#
# CRANEPLAN_GIT_REV is the revision every shard records as its code version (the build has
# no .git to ask); give the one of the checkout, so that shards from this image and from a
# native build of the same revision are byte-identical.

# Build: the release binary (Rust 1.95 on Debian 12).
FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
COPY . .
ARG CRANEPLAN_GIT_REV=unknown
ENV CRANEPLAN_GIT_REV=${CRANEPLAN_GIT_REV}
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked -p craneplan-app \
    && install -D -m 0755 target/release/craneplan /out/craneplan

# Run: Debian 12 with the binary and the assets (crane description, scenarios, shipped
# models; the binary embeds the defaults, the files are there for --crane and --scenario
# files). Runs as the unprivileged user 10001; a mounted data volume must be writable by it
# (the Kubernetes manifest's fsGroup).
FROM debian:bookworm-slim
RUN groupadd --system --gid 10001 craneplan \
    && useradd --system --uid 10001 --gid 10001 --home-dir /data --no-create-home craneplan \
    && mkdir -p /data && chown 10001:10001 /data
COPY --from=build /out/craneplan /usr/local/bin/craneplan
COPY assets /usr/share/craneplan/assets
USER 10001
WORKDIR /data
ENTRYPOINT ["craneplan"]
CMD ["--help"]
