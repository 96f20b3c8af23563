# granular-server in an image: built with the project's own set-up script on Debian bookworm
# (the distribution CI runs on), run as a non-root user with the data directory as a volume.
#   docker build -f docker/Dockerfile -t granular-texture .
#   docker run -p 127.0.0.1:8080:8080 -v granular-data:/data granular-texture
# BASE names the Debian bookworm image both stages start from: Docker Hub's by default, or one
# made locally where no image registry is reachable (scripts/container-test.sh imports one
# from debootstrap as localhost/debian:bookworm). Both stages use it, rather than a -slim
# runtime, so that one base image is all a build needs.
ARG BASE=debian:bookworm

FROM ${BASE} AS build
WORKDIR /src
# The set-up script alone first: the packages' layer is then rebuilt only when it changes.
COPY scripts/setup.sh scripts/setup.sh
RUN scripts/setup.sh --build
# Only what the two programs are built from (no tests/, docs/, web/), so that an edit
# elsewhere does not invalidate the compile's layer.
COPY CMakeLists.txt CMakePresets.json ./
COPY core core
COPY api api
COPY server server
RUN cmake --preset release -DGRANULAR_BUILD_TESTS=OFF -DGRANULAR_BUILD_BENCHMARKS=OFF \
 && cmake --build --preset release --target granular-server granular

FROM ${BASE} AS runtime
COPY scripts/setup.sh /usr/local/share/granular/setup.sh
# The runtime list includes curl, which the HEALTHCHECK below runs. apt-get clean: a
# debootstrap base, unlike Docker Hub's, keeps the downloaded .deb files.
RUN /usr/local/share/granular/setup.sh --runtime \
 && apt-get clean && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/build/release/server/granular-server /usr/local/bin/
COPY --from=build /src/build/release/server/granular /usr/local/bin/
COPY web /usr/local/share/granular/web
# A fixed numeric uid, so that USER is numeric (Kubernetes' runAsNonRoot can only verify a
# number) and a host directory mounted at /data can be given to it (chown 10001).
RUN groupadd --gid 10001 granular \
 && useradd --uid 10001 --gid granular --create-home --home-dir /home/granular granular \
 && mkdir -p /data && chown granular:granular /data
USER 10001:10001
WORKDIR /home/granular
# A new named volume is filled from the image's /data, so it starts owned by that user.
VOLUME /data
EXPOSE 8080
# Inside a container the server must listen beyond loopback for -p to reach it.
ENV GRANULAR_HOST=0.0.0.0 GRANULAR_PORT=8080 GRANULAR_DATA=/data \
    GRANULAR_WEB=/usr/local/share/granular/web
# The shell form reads GRANULAR_PORT when the check runs, so it follows a port changed with
# -e (the container test runs the server on the host's network, on a free port). Only
# Docker's image format keeps a HEALTHCHECK: podman build needs --format docker.
HEALTHCHECK --interval=30s --timeout=5s --start-period=5s --retries=3 \
  CMD curl -fsS -o /dev/null "http://127.0.0.1:${GRANULAR_PORT}/healthz" || exit 1
# SIGTERM makes the server checkpoint its running experiments, queue them again and exit 0.
STOPSIGNAL SIGTERM
ENTRYPOINT ["granular-server"]
