#!/usr/bin/env bash
# The project's main job: the closed-loop co-simulation of the paper's experiments (section 7).
# Builds the FMUs (cargo xtask dist: dist/*.fmu, dist/teleop.ssp and the URDF models dist/urdf/), then runs every scenario
# of cosim/data/paper.json through the Rust co-simulation runner (teleop-cosim paper): prints
# the table beside the paper's bounds and writes CSVs and SVG plots (Figs. 11-13) into out/.
# Extra arguments go to `teleop-cosim paper` (e.g. --docs docs/cosim).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo xtask dist
cargo run --release -q -p cosim --bin teleop-cosim -- paper "$@"
