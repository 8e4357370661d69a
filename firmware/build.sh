#!/usr/bin/env bash
# Builds the sketches in firmware/ for an Arduino UNO (Debian's arduino-mk toolchain) and
# prints each one's program size, then the simulation harness (firmware/sim/harness.c, gcc
# on Debian's libsimavr-dev); stops at the first that does not compile.
#
#   firmware/build.sh [-o DIR] [-D NAME=VALUE]... [SKETCH]...
#
# SKETCH: the sketches to build (every one by default). -o DIR keeps the builds there
# (DIR/SKETCH.elf, DIR/SKETCH.hex and DIR/harness); without it they go to a temporary
# folder, removed at the end. -D NAME=VALUE defines a constant for the sketches, as
# -D SENSOR_COUNT=1 for hcsr04_multi. The checkout stays as it was.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
out=
defines=()
while getopts "o:D:" option; do
    case $option in
        o) out=$OPTARG ;;
        D) defines+=("-D$OPTARG") ;;
        *) echo "usage: $0 [-o DIR] [-D NAME=VALUE]... [SKETCH]..." >&2; exit 2 ;;
    esac
done
shift $((OPTIND - 1))
if [ -z "$out" ]; then
    out=$(mktemp -d)
    trap 'rm -rf "$out"' EXIT
fi
mkdir -p "$out"
out=$(cd "$out" && pwd)
sketches=("$@")
if [ ${#sketches[@]} = 0 ]; then
    for sketch in "$here"/*/*.ino; do
        sketches+=("$(basename "$(dirname "$sketch")")")
    done
fi
for name in "${sketches[@]}"; do
    dir=$here/$name
    [ -f "$dir/$name.ino" ] || { echo "firmware: no sketch $dir/$name.ino" >&2; exit 2; }
    log=$out/$name.log
    make -C "$dir" -f "$here/uno.mk" OBJDIR="$out/obj/$name" SKETCH_DEFINES="${defines[*]}" \
        > "$log" 2>&1 || {
        cat "$log"
        echo "firmware: $name does not compile" >&2
        exit 1
    }
    cp "$out/obj/$name/${name}_.elf" "$out/$name.elf"
    cp "$out/obj/$name/${name}_.hex" "$out/$name.hex"
    # the size as the toolchain prints it: "Program:    4030 bytes (12.3% Full)"
    size=$(grep -m1 '^Program:' "$log" | tr -s ' ' | cut -d' ' -f2-)
    echo "firmware: $name builds for the UNO; program: $size"
done
gcc -std=c11 -O2 -Wall -Wextra -Werror -I/usr/include/simavr "$here/sim/harness.c" \
    -o "$out/harness" -lsimavr -lm || {
    echo "firmware: the harness does not compile (it needs gcc and Debian's simavr" \
        "libsimavr-dev)" >&2
    exit 1
}
echo "firmware: the simulation harness builds: $out/harness"
