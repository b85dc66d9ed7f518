#!/usr/bin/env bash
# Measures the reference jobs as whole processes and writes the table of
# docs/performance.md: the one command that regenerates it.
#
#   benches/performance.sh                 # 5 runs of each job, on a quiet machine
#   RUNS=10 benches/performance.sh         # more runs
#   TABLES=resolutions benches/performance.sh  # only the resolution table
#   QUICK=1 RUNS=1 RES_RUNS=1 benches/performance.sh  # a smoke test at --resolution
#                                          # 100 (and 60, 100 for the resolution
#                                          # table); writes $TMPDIR/performance-quick.md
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
# The resolution table (TABLES=resolutions, or both by default): 24 copies at
# --resolution 400, 800, 1200, 1600 and 2000 (RESOLUTIONS), by default and
# with --min-wall 0, and Blender at those up to 1200 (BLENDER_UP_TO), each
# job RES_RUNS times (default 2), alternated as above, with the triangles
# and the size of the STL written (from futurist's report and the file).
#
# The tables go to stdout and, atomically, into $OUT (default
# docs/performance.md) between their `performance.sh` markers; a file
# without them is written whole.
set -euo pipefail
export LC_ALL=C
cd "$(dirname "$0")/.."

RUNS=${RUNS:-5}
RES_RUNS=${RES_RUNS:-2}
QUICK=${QUICK:-0}
WARMUP=${WARMUP:-1}
TABLES=${TABLES:-all}
PYTHON=${PYTHON:-python3}
MODEL=tests/data/CesiumMan/CesiumMan.glb
if [ "$QUICK" = 1 ]; then
    RES=100
    RESOLUTIONS=${RESOLUTIONS:-60 100}
    BLENDER_UP_TO=${BLENDER_UP_TO:-100}
    OUT=${OUT:-${TMPDIR:-/tmp}/performance-quick.md}
else
    RES=400
    RESOLUTIONS=${RESOLUTIONS:-400 800 1200 1600 2000}
    BLENDER_UP_TO=${BLENDER_UP_TO:-1200}
    OUT=${OUT:-docs/performance.md}
fi
for n in "$RUNS" "$RES_RUNS"; do
    case $n in '' | *[!0-9]* | 0)
        echo "performance.sh: RUNS and RES_RUNS must be whole numbers above 0, not '$n'" >&2
        exit 2
        ;;
    esac
done
case $TABLES in all | reference | resolutions) ;; *)
    echo "performance.sh: TABLES must be all, reference or resolutions, not '$TABLES'" >&2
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

if "$PYTHON" -c 'import bpy' >/dev/null 2>&1; then
    BLENDER=1
else
    BLENDER=0
fi

# A job's name says what it runs: the reference jobs by name; r<N> and
# r<N>-mw0 the 24 copies at --resolution N (by default, --min-wall 0); b<N>
# Blender's remesh of them at N voxels, like `blender` at $RES.
flags() {
    case $1 in
    default) echo "--count 24 --resolution $RES" ;;
    min-wall-0) echo "--count 24 --resolution $RES --min-wall 0" ;;
    exploded) echo "--technique exploded --copies 4 --resolution $RES" ;;
    elastic) echo "--technique elastic --resolution $RES" ;;
    spatial-joints) echo "--technique spatial --parts joints --resolution $RES" ;;
    r*-mw0) n=${1#r} && echo "--count 24 --resolution ${n%-mw0} --min-wall 0" ;;
    r*) echo "--count 24 --resolution ${1#r}" ;;
    esac
}

# Blender's voxels along the longest side for a peer job, or nothing.
peer_res() {
    case $1 in
    blender) echo "$RES" ;;
    b*) echo "${1#b}" ;;
    esac
}

# The command a reader would type, for the table.
shown() {
    local n
    n=$(peer_res "$1")
    if [ -n "$n" ]; then
        echo "python3 benches/peers/blender.py $MODEL 24 $n out.stl"
    else
        echo "futurist sculpt $MODEL -o out.stl $(flags "$1")"
    fi
}

# Runs job $1 once; with $2 = record, appends "seconds kilobytes triangles
# bytes" to its file (triangles from futurist's report or Blender's line,
# bytes of the STL written).
run() {
    local job=$1 t0 t1 kb tris bytes n
    local cmd
    n=$(peer_res "$job")
    if [ -n "$n" ]; then
        cmd=("$PYTHON" benches/peers/blender.py "$MODEL" 24 "$n" "$work/$job.stl")
    else
        # shellcheck disable=SC2207 # the flags are words without spaces
        cmd=("$BIN" sculpt "$MODEL" -o "$work/$job.stl" -q --report "$work/$job.json" $(flags "$job"))
    fi
    t0=$EPOCHREALTIME
    if ! /usr/bin/time -v -o "$work/time" "${cmd[@]}" >"$work/stdout" 2>"$work/stderr"; then
        echo "performance.sh: the $job job failed: ${cmd[*]}" >&2
        cat "$work/stderr" >&2
        exit 1
    fi
    t1=$EPOCHREALTIME
    if [ -n "$n" ]; then
        cp "$work/stdout" "$work/$job.out"
        tris=$(grep -o 'polys_out=[0-9]*' "$work/$job.out" | cut -d= -f2)
    else
        tris=$(grep -o '"triangles": *[0-9]*' "$work/$job.json" | tail -1 | grep -o '[0-9]*$')
    fi
    bytes=$(stat -c %s "$work/$job.stl")
    rm -f "$work/$job.stl"
    kb=$(awk -F': ' '/Maximum resident set size/ { print $2 }' "$work/time")
    [ "${2:-}" = record ] && echo "$t0 $t1 $kb ${tris:-0} $bytes" |
        awk '{ printf "%.3f %d %d %d\n", $2 - $1, $3, $4, $5 }' >>"$work/$job.runs"
    return 0
}

# Runs the jobs named after $1 (runs per job) once each to warm up, then
# the rounds, in reverse order every other round.
measure() {
    local runs=$1 job round k
    shift
    local jobs=("$@") order
    if [ "$WARMUP" != 0 ]; then
        for job in "${jobs[@]}"; do
            echo "performance.sh: warm-up $job" >&2
            run "$job"
        done
    fi
    for ((round = 1; round <= runs; round++)); do
        order=("${jobs[@]}")
        if ((round % 2 == 0)); then
            order=()
            for ((k = ${#jobs[@]} - 1; k >= 0; k--)); do order+=("${jobs[k]}"); done
        fi
        for job in "${order[@]}"; do
            echo "performance.sh: run $round/$runs $job" >&2
            run "$job" record
        done
    done
}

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
# Median peak memory of job $1's runs, as "N MB" or "N.NN GB".
memory() {
    median "$work/$1.runs" 2 | awk '{ m = $1 / 1024; if (m >= 1000) printf "%.2f GB", m / 1024; else printf "%.0f MB", m }'
}
# Median time of job $1, "T s (fastest-slowest)" over several runs.
timed() {
    local f=$work/$1.runs
    if [ "$(wc -l <"$f")" -gt 1 ]; then
        printf '%.2f s (%s)' "$(median "$f" 1)" "$(range "$f" 1 %.2f)"
    else
        printf '%.2f s' "$(median "$f" 1)"
    fi
}

REFERENCE=(default min-wall-0 exploded elastic spatial-joints)
[ "$BLENDER" = 1 ] && REFERENCE+=(blender)
SWEEP=()
for n in $RESOLUTIONS; do
    SWEEP+=("r$n" "r$n-mw0")
    [ "$BLENDER" = 1 ] && [ "$n" -le "$BLENDER_UP_TO" ] && SWEEP+=("b$n")
done
[ "$TABLES" != resolutions ] && measure "$RUNS" "${REFERENCE[@]}"
[ "$TABLES" != reference ] && measure "$RES_RUNS" "${SWEEP[@]}"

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
peer=Blender
for f in "$work"/*.out; do
    [ -f "$f" ] && peer=$(grep -o 'tool=[^ ]*' "$f" | cut -d= -f2 | sed 's/^blender-/Blender /') && break
done
not_run="not run: \`bpy\` does not import in \`$PYTHON\` (see [benches/peers/blender.py](../benches/peers/blender.py))"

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

# The reference table.
reference_table() {
    local job f t m d g b ratio line runs="$RUNS runs of each job, alternated"
    [ "$RUNS" = 1 ] && runs="one run of each job"
    echo "Whole processes, STL out, CesiumMan (\`$MODEL\`), $runs;"
    echo "the median wall time, the fastest and slowest run, and the median peak memory (maximum resident set size)."
    echo
    echo "| job | command | time (median) | fastest-slowest | peak memory (median) |"
    echo "|---|---|---|---|---|"
    for job in "${REFERENCE[@]}"; do
        f=$work/$job.runs
        t=$(median "$f" 1)
        printf '| %s | `%s` | %.2f s | %s s | %s |\n' "$(label "$job")" "$(shown "$job")" \
            "$t" "$(range "$f" 1 %.2f)" "$(memory "$job")"
    done
    [ "$BLENDER" = 0 ] && echo "| Blender voxel remesh, 24 copies | \`$(shown blender)\` | $not_run | | |"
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
}

# The resolution table.
resolution_table() {
    local n r b runs="$RES_RUNS runs of each job, alternated"
    [ "$RES_RUNS" = 1 ] && runs="one run of each job"
    echo "24 copies of CesiumMan's walk, 100 mm tall, whole processes, STL out, $runs: median wall time"
    echo "(fastest-slowest), median peak memory, the triangles and the size of the STL written; the last"
    echo "column is $peer's median time over futurist's default one."
    echo
    echo "| voxels along the longest side | futurist default | memory | triangles | STL | futurist \`--min-wall 0\` | $peer | its memory | $peer / futurist |"
    echo "|---|---|---|---|---|---|---|---|---|"
    for n in $RESOLUTIONS; do
        r=$work/r$n.runs
        printf '| %s | %s | %s | %s | %s | %s |' "$n" "$(timed "r$n")" "$(memory "r$n")" \
            "$(median "$r" 3 | awk '{ printf "%.2f M", $1 / 1e6 }')" \
            "$(median "$r" 4 | awk '{ printf "%.0f MB", $1 / 1e6 }')" "$(timed "r$n-mw0")"
        b=$work/b$n.runs
        if [ -f "$b" ]; then
            printf ' %s | %s | %.1fx |\n' "$(timed "b$n")" "$(memory "b$n")" \
                "$(awk -v a="$(median "$b" 1)" -v c="$(median "$r" 1)" 'BEGIN { print a / c }')"
        elif [ "$BLENDER" = 0 ]; then
            echo " $not_run | | |"
        else
            echo " not run past $BLENDER_UP_TO | | |"
        fi
    done
}

# Writes table $2 between the markers named $1 in $OUT (atomically).
put() {
    local begin="<!-- performance.sh: $1begin -->" end="<!-- performance.sh: $1end -->"
    local tmp=$OUT.tmp.$$
    if [ -f "$OUT" ] && grep -qF "$begin" "$OUT" && grep -qF "$end" "$OUT"; then
        awk -v b="$begin" -v e="$end" -v t="$2" '
            $0 == b { print; while ((getline l < t) > 0) print l; skip = 1; next }
            $0 == e { skip = 0 }
            !skip' "$OUT" >"$tmp"
    elif [ -f "$OUT" ]; then
        { cat "$OUT"; echo; echo "$begin"; cat "$2"; echo "$end"; } >"$tmp"
    else
        { echo "# Performance"; echo; echo "$begin"; cat "$2"; echo "$end"; } >"$tmp"
    fi
    mv "$tmp" "$OUT"
}

stamp() {
    echo "Measured by \`benches/performance.sh\` on $(date -u '+%Y-%m-%d') at futurist \`$commit\`:"
    echo "$(nproc) cores ($cpu), $mem of memory, OpenVDB $vdb."
    [ "$QUICK" = 1 ] && echo "**QUICK=1: a smoke test at \`--resolution $RES\`, not the reference jobs.**"
    echo
}

if [ "$TABLES" != resolutions ]; then
    { stamp; reference_table; } >"$work/reference.md"
    cat "$work/reference.md"
    put "" "$work/reference.md"
fi
if [ "$TABLES" != reference ]; then
    { stamp; resolution_table; } >"$work/resolutions.md"
    cat "$work/resolutions.md"
    put "resolutions " "$work/resolutions.md"
fi
echo "performance.sh: wrote $OUT" >&2
