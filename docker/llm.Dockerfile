# syntax=docker/dockerfile:1
# GRACE llm service (grace-llm): Score(scenes, actions) with the top-k cache. The backend is chosen by GRACE_BACKEND (see deploy/).
# Build from the repository root:
#   docker build -f docker/llm.Dockerfile -t grace-llm .
# The build stage is the same, byte for byte, in all four Dockerfiles: it builds
# all four services and the CLI in one step, so on one host the layer cache
# (Docker, BuildKit, podman/buildah) compiles the project once for all four
# images (tests/deploy/structure_test.py keeps the stages identical).

FROM debian:bookworm AS build
# The packages of .ci/packages.txt that compiling needs (no test, benchmark or
# Python packages: the image is built with GRACE_TESTS=OFF GRACE_BENCHMARKS=OFF).
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
      build-essential cmake ninja-build pkg-config \
      protobuf-compiler protobuf-compiler-grpc libprotobuf-dev libgrpc++-dev libgrpc-dev \
      libeigen3-dev libcurl4-openssl-dev libspdlog-dev libfmt-dev prometheus-cpp-dev \
      libsvm-dev liblinear-dev libxgboost-dev xgboost libsqlite3-dev libhiredis-dev \
      libcli11-dev nlohmann-json3-dev libcpp-httplib-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY CMakeLists.txt ./
COPY proto proto
COPY common common
COPY services services
COPY tools tools
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DGRACE_TESTS=OFF -DGRACE_BENCHMARKS=OFF \
 && cmake --build build --target grace-orchestrator grace-gate grace-llm grace-autoencoder grace \
 && strip build/services/orchestrator/grace-orchestrator build/services/gate/grace-gate \
      build/services/llm/grace-llm build/services/autoencoder/grace-autoencoder build/tools/grace

FROM debian:bookworm-slim
# Only the shared libraries the two binaries load (tests/deploy checks this
# list against ldd of the built binaries).
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
      ca-certificates libgrpc++1.51 libprotobuf32 libcurl4 libspdlog1.10 libfmt9 \
      libprometheus-cpp-pull1.0 libprometheus-cpp-core1.0 libsvm3 liblinear4 libxgboost0 \
      libsqlite3-0 libhiredis0.14 libcpp-httplib0.11 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --user-group --home-dir /var/lib/grace --create-home --shell /usr/sbin/nologin grace
COPY --from=build /src/build/services/llm/grace-llm /usr/local/bin/grace-llm
# `grace health` is the HEALTHCHECK client (Debian has no grpc_health_probe).
COPY --from=build /src/build/tools/grace /usr/local/bin/grace
USER 10001:10001
WORKDIR /var/lib/grace
ENV GRACE_LISTEN=0.0.0.0:7102 \
    GRACE_METRICS_LISTEN=0.0.0.0:9102
# gRPC, Prometheus /metrics
EXPOSE 7102 9102
# Follows GRACE_LISTEN; SERVING only once the model is loaded.
HEALTHCHECK --interval=10s --timeout=3s --start-period=30s --retries=3 CMD ["grace", "health", "--quiet"]
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/grace-llm"]
