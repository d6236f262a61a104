#!/usr/bin/env bash
# Installs the Debian packages eigenskill needs. Idempotent and quiet when all are present.
# usage: scripts/install-deps.sh [build|test|demo|browser|fuzz]...
set -euo pipefail
build=(cmake g++ make pkg-config libeigen3-dev libcli11-dev nlohmann-json3-dev libfmt-dev libpng-dev libturbojpeg0-dev
       libmujoco-dev libosmesa6-dev libgtest-dev libgmock-dev libbenchmark-dev
       pybind11-dev python3-dev python3-numpy)
test=(python3-scipy python3-sklearn python3-matplotlib python3-pytest libopenblas0-pthread python3-opencv)
browser=(chromium)
fuzz=(clang-16 libfuzzer-16-dev libclang-rt-16-dev)
want=("${build[@]}")
for group in "$@"; do
  case "$group" in
    build) ;;
    test|demo) want+=("${test[@]}") ;;
    browser) want+=("${browser[@]}") ;;
    fuzz) want+=("${fuzz[@]}") ;;
    *) echo "install-deps: unknown group '$group' (use build, test, demo, browser or fuzz)" >&2; exit 2 ;;
  esac
done
missing=()
for p in "${want[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: missing Debian packages: ${missing[*]}; run as root or: sudo apt-get install ${missing[*]}" >&2
  exit 1
fi
echo "install-deps: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq >/dev/null
apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
