#!/usr/bin/env bash
# Seeds from examples/ (JSON and their CDR encodings) plus tests/fuzz/corpus/, replayed through
# both fuzz targets. Usage: replay.sh MAKE_FUZZ_SEEDS FUZZ_REPLAY SOURCE_DIR SEEDS_DIR
set -euo pipefail
MAKE_SEEDS=$1 REPLAY=$2 SRC=$3 SEEDS=$4
# A decoder that trusts a size in a sample (tests/fuzz/findings/README.md) must fail here, not
# take the machine's memory: 1 GiB of address space is far above what any corpus input needs.
ulimit -v 1048576
rm -rf "$SEEDS"
shopt -s nullglob
examples=("$SRC"/examples/*.request.json)
if ((${#examples[@]} > 0)); then "$MAKE_SEEDS" "$SEEDS" "${examples[@]}"; fi
mkdir -p "$SEEDS/json" "$SEEDS/idl"
"$REPLAY" json "$SEEDS/json" "$SRC/tests/fuzz/corpus/json"
"$REPLAY" idl "$SEEDS/idl" "$SRC/tests/fuzz/corpus/idl"
