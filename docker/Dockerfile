# granular-server in an image: built with the project's own set-up script on Debian bookworm
# (the distribution CI runs on), run as a non-root user with the data directory as a volume.
#   docker build -f docker/Dockerfile -t granular-texture .
#   docker run -p 8080:8080 -v granular-data:/data granular-texture
FROM debian:bookworm AS build
WORKDIR /src
COPY scripts/setup.sh scripts/setup.sh
RUN scripts/setup.sh --build
COPY . .
RUN cmake --preset release -DGRANULAR_BUILD_TESTS=OFF -DGRANULAR_BUILD_BENCHMARKS=OFF \
 && cmake --build --preset release --target granular-server granular

FROM debian:bookworm-slim AS runtime
COPY scripts/setup.sh /usr/local/share/granular/setup.sh
RUN /usr/local/share/granular/setup.sh --runtime && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/build/release/server/granular-server /usr/local/bin/
COPY --from=build /src/build/release/server/granular /usr/local/bin/
COPY web /usr/local/share/granular/web
RUN useradd --system --create-home --home-dir /home/granular granular \
 && mkdir -p /data && chown granular /data
USER granular
VOLUME /data
EXPOSE 8080
# Inside a container the server must listen beyond loopback for -p to reach it.
ENV GRANULAR_HOST=0.0.0.0 GRANULAR_PORT=8080 GRANULAR_DATA=/data \
    GRANULAR_WEB=/usr/local/share/granular/web
HEALTHCHECK --interval=30s --timeout=5s --start-period=5s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
STOPSIGNAL SIGTERM
ENTRYPOINT ["granular-server"]
