# motionstyle-server and motionstyle-client in a small Debian 12 image.
#
#   docker build -f deploy/Dockerfile -t motionstyle .
#   docker run -p 50051:50051 -p 9090:9090 -v motionstyle-styles:/var/lib/motionstyle motionstyle
#
# Both stages install their packages with deploy/install-deps.sh, the project's one
# dependency list, so the image needs nothing the README's fresh-machine steps do not.
# deploy/chroot-check.sh runs the same steps in a debootstrapped bookworm root (Docker does
# not run on the build machines).

# ---- build ---------------------------------------------------------------------------------
FROM debian:bookworm-slim AS build
COPY deploy/install-deps.sh /src/deploy/install-deps.sh
# Dependencies first: this layer is cached while only the sources change.
RUN /src/deploy/install-deps.sh --build && rm -rf /var/lib/apt/lists/*
COPY . /src
WORKDIR /src
# Portable code (no -march=native: the image runs on other CPUs than the one that built it);
# no tests or benchmarks in the image. The installed default model is the one the engine
# falls back to (<prefix>/share/motionstyle/default.safetensors).
# Built in a folder of its own, so that deploy/test.sh's tree (tests on) is never this one.
RUN rm -rf build-image \
 && cmake -S . -B build-image -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=/usr/local \
      -DMOTIONSTYLE_NATIVE=OFF -DMOTIONSTYLE_BUILD_TESTS=OFF -DMOTIONSTYLE_BUILD_BENCH=OFF \
 && cmake --build build-image -j"$(nproc)" --target motionstyle-server motionstyle-client \
 && cmake --install build-image --strip \
 && test -x /usr/local/bin/motionstyle-server && test -x /usr/local/bin/motionstyle-client \
 && test -f /usr/local/share/motionstyle/default.safetensors

# ---- runtime -------------------------------------------------------------------------------
FROM debian:bookworm-slim
COPY deploy/install-deps.sh /tmp/install-deps.sh
RUN /tmp/install-deps.sh --runtime && rm -rf /var/lib/apt/lists/* /tmp/install-deps.sh
COPY --from=build /usr/local/bin/motionstyle-server /usr/local/bin/motionstyle-client /usr/local/bin/
COPY --from=build /usr/local/share/motionstyle/default.safetensors /usr/local/share/motionstyle/default.safetensors
# A fixed uid/gid, so a mounted volume's ownership can be set from outside (Kubernetes'
# fsGroup, docker's --user).
RUN groupadd --system --gid 10001 motionstyle \
 && useradd --system --uid 10001 --gid motionstyle --home-dir /var/lib/motionstyle --shell /usr/sbin/nologin motionstyle \
 && mkdir -p /var/lib/motionstyle && chown motionstyle:motionstyle /var/lib/motionstyle
USER motionstyle
# The style store: registered styles survive restarts when this is a persistent volume.
VOLUME /var/lib/motionstyle
# 50051: gRPC (StyleService, grpc.health.v1, reflection); 9090: Prometheus /metrics.
EXPOSE 50051 9090
ENV MOTIONSTYLE_MODEL=/usr/local/share/motionstyle/default.safetensors
HEALTHCHECK --interval=10s --timeout=6s --start-period=20s --retries=3 \
  CMD ["motionstyle-client", "--server", "localhost:50051", "health"]
# SIGTERM (docker stop) lets running streams finish within the server's grace period.
STOPSIGNAL SIGTERM
ENTRYPOINT ["motionstyle-server", "--listen", "0.0.0.0:50051", "--metrics", "0.0.0.0:9090", "--store", "/var/lib/motionstyle"]
