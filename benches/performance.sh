#!/usr/bin/env bash
# Measures the reference jobs as whole processes and writes the table of
# docs/performance.md: the one command that regenerates it.
#
#   benches/performance.sh                 # 5 runs of each job, on a quiet machine
#   RUNS=10 benches/performance.sh         # more runs
#   QUICK=1 RUNS=1 benches/performance.sh  # a smoke test at --resolution 100; writes
#                                          # $TMPDIR/performance-quick.md, not docs/
#
# The jobs (CesiumMan, bundled in tests/data): 24 copies at --resolution 400
# by default and with --min-wall 0; the exploded snapshot, every triangle x 4
# copies; motion elasticity; the spatial snapshot by joints; and the peer,
# Blender's voxel remesh of the same 24-copy job (benches/peers/blender.py),
# when `bpy` imports in $PYTHON (default python3; see that file's header to
# install it). Each run is a whole process under /usr/bin/time -v (installed
# with apt-get when missing): wall time from the shell's clock, peak memory as
# the maximum resident set size. One unrecorded warm-up run of each job comes
# first (WARMUP=0 skips it); then the jobs alternate, in reverse order every
# other round, so that the machine's drift falls on all of them alike.
#
# The table goes to stdout and, atomically, into $OUT (default
# docs/performance.md) between its two `performance.sh` markers; a file
# without them is written whole.
set -euo pipefail
export LC_ALL=C
cd "$(dirname "$0")/.."

RUNS=${RUNS:-5}
QUICK=${QUICK:-0}
WARMUP=${WARMUP:-1}
PYTHON=${PYTHON:-python3}
MODEL=tests/data/CesiumMan/CesiumMan.glb
if [ "$QUICK" = 1 ]; then
    RES=100
    OUT=${OUT:-${TMPDIR:-/tmp}/performance-quick.md}
else
    RES=400
    OUT=${OUT:-docs/performance.md}
fi
case $RUNS in '' | *[!0-9]* | 0)
    echo "performance.sh: RUNS must be a whole number above 0, not '$RUNS'" >&2
    exit 2
    ;;
esac

if [ ! -x /usr/bin/time ]; then
    sudo=""
    [ "$(id -u)" = 0 ] || sudo=sudo
    $sudo apt-get install -y time >&2
fi

cargo build --release --bin futurist >&2
BIN=${CARGO_TARGET_DIR:-target}/release/futurist
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

JOBS=(default min-wall-0 exploded elastic spatial-joints)
if "$PYTHON" -c 'import bpy' >/dev/null 2>&1; then
    JOBS+=(blender)
    BLENDER=1
else
    BLENDER=0
fi

# The job's flags after `futurist sculpt MODEL -o OUT`, or the peer's command.
flags() {
    case $1 in
    default) echo "--count 24 --resolution $RES" ;;
    min-wall-0) echo "--count 24 --resolution $RES --min-wall 0" ;;
    exploded) echo "--technique exploded --copies 4 --resolution $RES" ;;
    elastic) echo "--technique elastic --resolution $RES" ;;
    spatial-joints) echo "--technique spatial --parts joints --resolution $RES" ;;
    esac
}

# The command a reader would type, for the table.
shown() {
    if [ "$1" = blender ]; then
        echo "python3 benches/peers/blender.py $MODEL 24 $RES out.stl"
    else
        echo "futurist sculpt $MODEL -o out.stl $(flags "$1")"
    fi
}

# Runs job $1 once; with $2 = record, appends "seconds kilobytes" to its file.
run() {
    local job=$1 t0 t1 kb
    local cmd
    if [ "$job" = blender ]; then
        cmd=("$PYTHON" benches/peers/blender.py "$MODEL" 24 "$RES" "$work/blender.stl")
    else
        # shellcheck disable=SC2207 # the flags are words without spaces
        cmd=("$BIN" sculpt "$MODEL" -o "$work/$job.stl" -q $(flags "$job"))
    fi
    t0=$EPOCHREALTIME
    if ! /usr/bin/time -v -o "$work/time" "${cmd[@]}" >"$work/stdout" 2>"$work/stderr"; then
        echo "performance.sh: the $job job failed: ${cmd[*]}" >&2
        cat "$work/stderr" >&2
        exit 1
    fi
    t1=$EPOCHREALTIME
    [ "$job" = blender ] && cp "$work/stdout" "$work/blender.out"
    kb=$(awk -F': ' '/Maximum resident set size/ { print $2 }' "$work/time")
    [ "${2:-}" = record ] && echo "$t0 $t1 $kb" | awk '{ printf "%.3f %d\n", $2 - $1, $3 }' >>"$work/$job.runs"
    return 0
}

if [ "$WARMUP" != 0 ]; then
    for job in "${JOBS[@]}"; do
        echo "performance.sh: warm-up $job" >&2
        run "$job"
    done
fi
for ((round = 1; round <= RUNS; round++)); do
    order=("${JOBS[@]}")
    if ((round % 2 == 0)); then
        order=()
        for ((k = ${#JOBS[@]} - 1; k >= 0; k--)); do order+=("${JOBS[k]}"); done
    fi
    for job in "${order[@]}"; do
        echo "performance.sh: run $round/$RUNS $job" >&2
        run "$job" record
    done
done

# Median of column $2 of file $1 (the mean of the middle two for an even count).
median() {
    sort -n -k"$2","$2" "$1" | awk -v c="$2" '{ v[NR] = $c }
        END { if (NR % 2) print v[(NR + 1) / 2]; else print (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
}
# "min-max" of column $2 of file $1.
range() {
    sort -n -k"$2","$2" "$1" | awk -v c="$2" -v f="$3" 'NR == 1 { lo = $c } { hi = $c }
        END { printf f "-" f "\n", lo, hi }'
}

cpu=$(awk -F': ' '/^model name/ { print $2; exit }' /proc/cpuinfo)
mem=$(awk '/^MemTotal/ { printf "%.1f GB", $2 / 1048576 }' /proc/meminfo)
vdb_h=${OPENVDB_ROOT:-/usr}/include/openvdb/version.h
if [ -f "$vdb_h" ]; then
    vdb=$(awk '/define OPENVDB_LIBRARY_(MAJOR|MINOR|PATCH)_VERSION_NUMBER/ { v = v (v ? "." : "") $3 }
        END { print v }' "$vdb_h")
else
    vdb=$(dpkg-query -W -f='${Version}' libopenvdb-dev 2>/dev/null || echo unknown)
fi
commit=$(git describe --always --dirty --abbrev=12 2>/dev/null || echo unknown)
peer=blender
[ "$BLENDER" = 1 ] && peer=$(grep -o 'tool=[^ ]*' "$work/blender.out" | cut -d= -f2 | sed 's/^blender-/Blender /')

label() {
    case $1 in
    default) echo "24 copies, default (walls checked)" ;;
    min-wall-0) echo "24 copies, \`--min-wall 0\`" ;;
    exploded) echo "exploded, every triangle x 4" ;;
    elastic) echo "elastic" ;;
    spatial-joints) echo "spatial by joints" ;;
    blender) echo "$peer voxel remesh, 24 copies" ;;
    esac
}

table=$work/table.md
{
    echo "Measured by \`benches/performance.sh\` on $(date -u '+%Y-%m-%d') at futurist \`$commit\`:"
    echo "$(nproc) cores ($cpu), $mem of memory, OpenVDB $vdb."
    [ "$QUICK" = 1 ] && echo "**QUICK=1: a smoke test at \`--resolution $RES\`, not the reference jobs.**"
    echo
    runs="$RUNS runs of each job, alternated"
    [ "$RUNS" = 1 ] && runs="one run of each job"
    echo "Whole processes, STL out, CesiumMan (\`$MODEL\`), $runs;"
    echo "the median wall time, the fastest and slowest run, and the median peak memory (maximum resident set size)."
    echo
    echo "| job | command | time (median) | fastest-slowest | peak memory (median) |"
    echo "|---|---|---|---|---|"
    for job in "${JOBS[@]}"; do
        f=$work/$job.runs
        t=$(median "$f" 1)
        m=$(median "$f" 2)
        printf '| %s | `%s` | %.2f s | %s s | %.0f MB |\n' "$(label "$job")" "$(shown "$job")" \
            "$t" "$(range "$f" 1 %.2f)" "$(echo "$m" | awk '{ print $1 / 1024 }')"
    done
    if [ "$BLENDER" = 0 ]; then
        echo "| Blender voxel remesh, 24 copies | \`$(shown blender)\` | not run: \`bpy\` does not import in \`$PYTHON\` (see [benches/peers/blender.py](../benches/peers/blender.py)) | | |"
    fi
    echo
    d=$(median "$work/default.runs" 1)
    g=$(median "$work/min-wall-0.runs" 1)
    ratio=$(awk -v a="$d" -v b="$g" 'BEGIN { printf "%.2f", a / b }')
    line="Medians: the default 24-copy job takes ${ratio}x its \`--min-wall 0\` run (the wall probe and the thickening)"
    if [ "$BLENDER" = 1 ]; then
        b=$(median "$work/blender.runs" 1)
        line="$line; $peer takes $(awk -v a="$b" -v c="$d" 'BEGIN { printf "%.2f", a / c }')x the default job"
        line="$line and $(awk -v a="$b" -v c="$g" 'BEGIN { printf "%.2f", a / c }')x the \`--min-wall 0\` one"
    fi
    echo "$line."
} >"$table"

cat "$table"

begin='<!-- performance.sh: begin -->'
end='<!-- performance.sh: end -->'
tmp=$OUT.tmp.$$
if [ -f "$OUT" ] && grep -qF "$begin" "$OUT" && grep -qF "$end" "$OUT"; then
    awk -v b="$begin" -v e="$end" -v t="$table" '
        $0 == b { print; while ((getline l < t) > 0) print l; skip = 1; next }
        $0 == e { skip = 0 }
        !skip' "$OUT" >"$tmp"
else
    { echo "# Performance"; echo; echo "$begin"; cat "$table"; echo "$end"; } >"$tmp"
fi
mv "$tmp" "$OUT"
echo "performance.sh: wrote $OUT" >&2
