#!/usr/bin/env bash
# The project's main job. For now: print the master and slave home poses and a few mapped
# poses from teleop-core (the closed-loop co-simulation of the paper's experiments replaces
# this once the FMUs exist).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo run --release -q -p teleop-core --example home_poses
