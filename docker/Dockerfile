# The motionprior-server image: a build stage that installs the build packages
# with the project's own deploy/setup.sh and builds the server and the CLI
# (release preset), and a runtime stage with only the packages that own the
# libraries those two load, the two programs and models/ (docs/deploy.md).
#
#   podman build --format docker -f docker/Dockerfile -t motionprior:0.1.0 .
#   docker build -f docker/Dockerfile -t motionprior:0.1.0 .
#
# Build arguments:
#   BASE  the Debian 12 image both stages start from (docker/test.sh passes one
#         it made with debootstrap where no registry is reachable)
#   JOBS  ninja's parallel compile jobs (default 1: a libtorch translation unit
#         takes ~1.5 GB, and on a shared 2-core machine one job leaves the other
#         core to its owner; a build host can give more)
# Compiler cache: mount a ccache directory at /ccache while building
# (podman build -v ~/.cache/ccache:/ccache ...); without one the build is cold.
ARG BASE=debian:bookworm

FROM ${BASE} AS build
WORKDIR /src
# setup.sh alone first: its layer (the build packages, ~2.3 GB) is reused until
# setup.sh itself changes, not rebuilt on every source edit.
COPY deploy/setup.sh deploy/setup.sh
RUN deploy/setup.sh && rm -rf /var/lib/apt/lists/*
COPY . .
# Declared here, not above: build arguments are part of a layer's cache key,
# and the setup layer does not depend on these.
ARG JOBS=1
# ccache keys on the locale too: docker/test.sh passes the host's, so that the
# host's cache hits; unset when empty, like a host without one.
ARG LANG
# The cache keys are relative to CCACHE_BASEDIR (as deploy/build.sh sets on the
# host), so objects compiled in a checkout elsewhere are hits in /src.
# Tests and benchmarks are off: the image ships neither.
RUN if [ -z "${LANG:-}" ]; then unset LANG; fi \
 && if mountpoint -q /ccache; then \
      export CCACHE_DIR=/ccache CCACHE_BASEDIR=/src CCACHE_NOHASHDIR=true; \
    else \
      export CCACHE_DISABLE=1; \
    fi \
 && cmake --preset release -DMOTIONPRIOR_BUILD_TESTS=OFF -DMOTIONPRIOR_BUILD_BENCH=OFF \
 && cmake --build --preset release -j "${JOBS}" --target motionprior-server motionprior \
 && docker/runtime-packages.sh build/release/server/motionprior-server build/release/client/motionprior \
      > /runtime-packages

FROM ${BASE} AS runtime
# Docs, man pages and translations of the ~250 runtime packages are not needed
# to serve (Debian's own slim images drop them the same way).
RUN printf '%s\n' 'path-exclude /usr/share/doc/*' 'path-include /usr/share/doc/*/copyright' \
      'path-exclude /usr/share/man/*' 'path-exclude /usr/share/locale/*' > /etc/dpkg/dpkg.cfg.d/motionprior-slim
COPY --from=build /runtime-packages /tmp/runtime-packages
# The build selected the OpenMP OpenBLAS (deploy/setup.sh: the reference BLAS
# makes libtorch ~29x slower) and the list names it; the loop makes sure the
# alternatives chose it here too instead of another provider apt pulled in.
RUN apt-get update -q \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $(cat /tmp/runtime-packages) \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb /tmp/runtime-packages \
 && for lib in libblas.so.3 liblapack.so.3 libopenblas.so.0; do \
      readlink -f "/usr/lib/x86_64-linux-gnu/$lib" | grep -q /openblas-openmp/ \
        || { echo "$lib is not the OpenMP OpenBLAS" >&2; exit 1; }; \
    done
# A fixed numeric id, so Kubernetes' runAsNonRoot can check it and a volume's
# owner is the same on every host.
RUN useradd --system --uid 10001 --user-group --home-dir /var/lib/motionprior --shell /usr/sbin/nologin motionprior \
 && install -d -o motionprior -g motionprior /var/lib/motionprior
COPY --from=build /src/build/release/server/motionprior-server /src/build/release/client/motionprior /usr/local/bin/
COPY docker/entrypoint.sh /usr/local/bin/motionprior-entrypoint
COPY docker/healthcheck.sh /usr/local/bin/motionprior-healthcheck
COPY docker/server.json /etc/motionprior/server.json
COPY models/ /opt/motionprior/models/
USER 10001:10001
WORKDIR /var/lib/motionprior
# The completion jobs' SQLite file (docker/server.json: completion.store).
VOLUME /var/lib/motionprior
ENV MOTIONPRIOR_SERVER_CONFIG=/etc/motionprior/server.json
# 50051: gRPC; 9090: Prometheus metrics when --metrics-address asks for them.
EXPOSE 50051 9090
# The server listens at once and reports NOT_SERVING until the model is loaded.
HEALTHCHECK --interval=15s --timeout=5s --start-period=60s --retries=3 CMD ["motionprior-healthcheck"]
STOPSIGNAL SIGTERM
ENTRYPOINT ["motionprior-entrypoint"]
