#!/usr/bin/env bash
# Theorem 1 (rdesign's explicit coefficients) against generic pole placement, Octave's `place`
# (octave-control, SLICOT SB01BD), on the same sliding-mode system, r = 1..10 lab-arm modes:
# rdesign designs the poles and its coefficients (one `rdesign placement --local` per r); Octave
# reads each result (jsondecode), builds x' = A0 x + B0 u with u = theta'' (the switching
# coefficients are the state feedback: K = [pb0, p0, pb, p, k]), runs place, and reports both
# methods' pole error (eig of the closed loop against the poles) and time side by side, and how
# far Octave's K is from rdesign's coefficients (single input: K is unique).
#   tests/placement/octave/place_compare.sh BUILD [RMAX] [--check]
# Exit 77 (skipped) without octave or its control package; with --check, exit 1 when one of
# rdesign's pole errors exceeds 1e-6, or where place is accurate (pole error < 1e-9) its K
# differs from rdesign's coefficients by more than 1e-6 (relative).
set -euo pipefail
BUILD=${1:?build directory}
RMAX=${2:-10}
CHECK=${3:-}
HERE=$(cd "$(dirname "$0")" && pwd)
if ! command -v octave >/dev/null; then
  echo "SKIP: octave is not installed (Debian: apt-get install octave octave-control)"
  exit 77
fi
if ! octave --no-gui --no-window-system --quiet --eval "pkg load control" >/dev/null 2>&1; then
  echo "SKIP: octave's control package is missing (Debian: apt-get install octave-control)"
  exit 77
fi
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
for r in $(seq 1 "$RMAX"); do
  cat >"$WORK/request_$r.json" <<JSON
{"arm": {"EI": 7.875, "rho_a": 0.405, "length": 1.0, "tip_mass": 0.1, "hub_inertia": 0.01,
         "g": 9.81},
 "tip_mass_range": [0.0999, 0.1001], "modes": $r,
 "design": {"enforce_sigma_condition": false},
 "verification": {"samples": 2, "gravity_slope_scan": false},
 "simulation": {"enabled": false}}
JSON
  "$BUILD/bin/rdesign" placement "$WORK/request_$r.json" --local --output "$WORK/result_$r.json" \
    >/dev/null
done
cd "$HERE"
octave --no-gui --no-window-system --quiet --eval \
  "place_compare('$WORK', $RMAX, $([[ $CHECK == --check ]] && echo true || echo false))"
