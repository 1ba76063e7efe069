#!/bin/sh
# Regenerate every benchmark table and figure of docs/benchmarks.md from scratch (or resume: finished
# trials are skipped), from the repository root:
#
#     sh scripts/reproduce_figures.sh [DB]        # default DB: bench.sqlite
#
# Runs the four suites at full size, the component scripts that store their medians as suite
# `components`, then writes docs/bench/trials.csv and the PNG figures under docs/bench/.
set -eu
DB="${1:-bench.sqlite}"
sgplan bench run all --db "$DB" --workers 2
python scripts/bench_scene.py --kind city --db "$DB" > /dev/null
python scripts/bench_mesh.py --db "$DB" > /dev/null
sgplan bench report --db "$DB" --csv docs/bench/trials.csv --plots docs/bench
