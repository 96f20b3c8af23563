#!/usr/bin/env bash
# Builds the project and starts its main job: granular-server on 127.0.0.1:8080 with the web
# page, its SQLite database and run files in ./data. Installs what is missing first.
# Extra arguments go to the server (see `granular-server --help`).
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/setup.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" --target granular-server
exec build/release/server/granular-server --data data --web web "$@"
