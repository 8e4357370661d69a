#!/usr/bin/env bash
# Builds every sketch in firmware/ for an Arduino UNO (Debian's arduino-mk toolchain) and
# prints each one's program size; stops at the first sketch that does not compile.
# The build files go to a temporary folder: the checkout stays as it was.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for sketch in "$here"/*/*.ino; do
    dir=$(dirname "$sketch")
    name=$(basename "$dir")
    make -C "$dir" -f "$here/uno.mk" OBJDIR="$work/$name" > "$work/$name.log" 2>&1 || {
        cat "$work/$name.log"
        echo "firmware: $name does not compile" >&2
        exit 1
    }
    # the size as the toolchain prints it: "Program:    4030 bytes (12.3% Full)"
    size=$(grep -m1 '^Program:' "$work/$name.log" | tr -s ' ' | cut -d' ' -f2-)
    echo "firmware: $name builds for the UNO; program: $size"
done
