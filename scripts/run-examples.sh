#!/usr/bin/env bash
# The main job: install what is missing, build, and run the paper examples.
# Results and plots land in out/examples/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
OUT=out/examples
mkdir -p "$OUT"
for request in examples/*.request.json; do
  [[ -e "$request" ]] || continue
  name=$(basename "$request" .request.json)
  kind=${name%%_*}
  echo "== $kind: $request"
  build/bin/rdesign "$kind" "$request" --local --output "$OUT/$name.result.json"
done
echo "results and plots in $OUT/"
