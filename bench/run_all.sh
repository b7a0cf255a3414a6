#!/usr/bin/env bash
# Runs every benchmark kind `palmpick bench` knows and keeps its JSON line in bench/results/.
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p bench/results
kinds=$(.venv/bin/python -c "from palmpick.commands.bench import KINDS; print(' '.join(sorted(KINDS)))")
for kind in $kinds; do
  echo "bench $kind" >&2
  .venv/bin/palmpick bench "$kind" --json | tee "bench/results/$kind.json"
done
