# docker compose -f docker/compose.yaml up --build
services:
  granular:
    image: granular-texture
    build:
      context: ..
      dockerfile: docker/Dockerfile
      args:
        # The Debian bookworm image both stages start from (docker/Dockerfile).
        BASE: ${GRANULAR_BASE:-debian:bookworm}
    # The host's port (GRANULAR_HOST_PORT, default 8080), on the loopback only.
    ports:
      - "127.0.0.1:${GRANULAR_HOST_PORT:-8080}:8080"
    # A named volume: filled from the image's /data at its creation, so owned by the image's
    # non-root user (a host directory must be writable by uid 10001).
    volumes:
      - granular-data:/data
    environment:
      GRANULAR_WORKERS: "1"
      # GRANULAR_TOKEN: "change-me"   # to require a bearer token on POST and DELETE
    restart: unless-stopped
    # On SIGTERM the server checkpoints its running experiments and exits 0 within seconds.
    stop_grace_period: 10s
volumes:
  granular-data:
