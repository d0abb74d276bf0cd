#!/usr/bin/env bash
# Flash and RAM bytes of generated C controllers on a Cortex-M4F.
#
#   bash bench/arm-size.sh FILE.c [FILE.c ...]
#
# Cross-compiles each file (C99, float controllers: `tessera emit-c ARTIFACT -o DIR --float`) with
# Debian's arm-none-eabi-gcc for -mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Os into an
# object file (no startup code, no libc: the controller needs neither), and reports from
# `arm-none-eabi-size -A`:
#   flash = .text + .rodata   (code and static const tables)
#   ram   = .data + .bss      (the controller has no mutable statics: expect 0)
# Installs gcc-arm-none-eabi with apt-get when it is missing (needs root or sudo).
set -euo pipefail

if [ "$#" -eq 0 ]; then
    echo "usage: bash bench/arm-size.sh FILE.c [FILE.c ...]" >&2
    exit 2
fi

CC=arm-none-eabi-gcc
SIZE=arm-none-eabi-size
if ! command -v "$CC" >/dev/null 2>&1; then
    echo "arm-none-eabi-gcc missing: installing Debian's gcc-arm-none-eabi" >&2
    SUDO=""
    if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
    $SUDO apt-get update -qq >&2
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends gcc-arm-none-eabi >&2
fi

FLAGS=(-std=c99 -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Os
       -ffunction-sections -fdata-sections -Wall -Wextra -Werror -pedantic)
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

echo "compiler: $("$CC" --version | head -n 1)"
echo "flags:    ${FLAGS[*]}"
printf '%-40s %8s %8s %8s %8s %8s %8s\n' file text rodata data bss flash ram
for c in "$@"; do
    o="$TMP/$(basename "${c%.c}").o"
    "$CC" "${FLAGS[@]}" -c "$c" -o "$o"
    # Sum the sections by kind (-ffunction-sections gives one .text.<fn> per function).
    read -r text rodata data bss < <("$SIZE" -A "$o" | awk '
        $1 ~ /^\.text/   { t += $2 }
        $1 ~ /^\.rodata/ { r += $2 }
        $1 ~ /^\.data/   { d += $2 }
        $1 ~ /^\.bss/    { b += $2 }
        END { printf "%d %d %d %d\n", t, r, d, b }')
    printf '%-40s %8d %8d %8d %8d %8d %8d\n' "$(basename "$c")" "$text" "$rodata" "$data" "$bss" \
        $((text + rodata)) $((data + bss))
done
