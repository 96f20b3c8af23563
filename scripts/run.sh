#!/usr/bin/env bash
# Builds the project and starts its main job. Installs what is missing first.
# Until the server lands (issue 4) the main job is the engine's demo: a small deposit rained
# on the rough base, periodic in x, printing per-step figures. Extra arguments go to it.
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/setup.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" --target granular-demo
exec build/release/server/granular-demo "$@"
