#!/usr/bin/env bash
# Installs, from Debian 12 packages, whatever rdesign needs that this machine lacks.
# Idempotent: asks apt only when a package is missing. Run as root (or with sudo).
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config git
  libeigen3-dev libceres-dev coinor-libipopt-dev
  libfastrtps-dev fastddsgen fastdds-tools
  # A client of another DDS vendor (clients/cyclone): Cyclone DDS and its IDL compiler idlc.
  cyclonedds-dev cyclonedds-tools
  nlohmann-json3-dev libcli11-dev libspdlog-dev libmatio-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  # GLPK: the LP of the weighting's log-Chebyshev W_c baseline (solvers/weighting/wc_lp.cc).
  libglpk-dev
  gnuplot-nox
  openssl iproute2 procps
  tcpdump
  jq
  # Headless Chromium: tests/service/report_test.cc loads the HTML reports and screenshots them.
  chromium
  # xmllint: tests/security/make_pki_test.sh reads the signed DDS Security grants.
  libxml2-utils
  # The bounded libFuzzer runs (tests/fuzz): clang and its sanitizer/libFuzzer runtimes, which
  # clang-14 only recommends (so --no-install-recommends would leave them out).
  clang-14 libclang-rt-14-dev
)

missing=()
for package in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$package")
  fi
done

if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
