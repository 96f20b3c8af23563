# docker compose -f docker/compose.yaml up --build
services:
  granular:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - granular-data:/data
    environment:
      GRANULAR_WORKERS: "1"
      # GRANULAR_TOKEN: "change-me"   # to require a bearer token on POST and DELETE
    restart: unless-stopped
    stop_grace_period: 10s
volumes:
  granular-data:
