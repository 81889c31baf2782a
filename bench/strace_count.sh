#!/usr/bin/env bash
# bench/strace_count.sh - `make bench-strace`: how many datagrams each process
# receives, counted with `strace -c -f` (every thread: LCM receives in a
# thread of its own). One short run of each:
#   system       apq_sim + two apq_robot, 5x5, BENCH_STRACE_TRIALS trials, on
#                the run's three buses (steps P, answers P+1, records P+2), and
#                again with every bus on one URL (the layout before issue 11's
#                phase 2);
#   bare, one    the bare lockstep (bench/lcm_lockstep.c) on one group/port,
#                as many rounds as the system made steps;
#   bare, split  the same with a port per direction.
# Per process: recvmsg calls (datagrams received; LCM reads one per call),
# sendmsg calls (datagrams sent), and the pselect6/read/write calls of the
# waits and LCM's notify pipe. Rates under strace mean nothing; counts do.
# strace is installed from Debian when missing (as root).
# Usage: bench/strace_count.sh [PORT]   uses PORT .. PORT+3
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/key.sh
port=${1:-7699}
trials=${BENCH_STRACE_TRIALS:-2000}
init=${BENCH_STRACE_INIT:-informed}
bare=build/bench/lcm_lockstep
if ! command -v strace >/dev/null; then
    if [ "$(id -u)" != 0 ]; then echo "error: strace is missing; need root (or sudo) for apt-get install strace" >&2; exit 1; fi
    echo "installing Debian package: strace"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq strace >/dev/null
fi
work=$(mktemp -d "${TMPDIR:-/tmp}/apq-strace.XXXXXX")
trap 'rm -rf "$work"' EXIT
url() { echo "udpm://239.255.76.67:$1?ttl=0"; }
traced() { # name cmd...: run cmd under strace -c -f, the summary into $work/name.txt
    local name=$1
    shift
    strace -f -c -o "$work/$name.txt" "$@"
}
count() { # file syscall -> calls
    # columns: % time, seconds, usecs/call, calls, [errors], syscall
    awk -v s="$2" '$NF == s { n = $4 } END { print n + 0 }' "$1"
}
report() { # label name...
    local label=$1
    shift
    printf '%s\n' "$label"
    printf '  %-10s %10s %10s %10s %10s %10s\n' process recvmsg sendmsg pselect6 read write
    for n in "$@"; do
        local f=$work/$n.txt
        printf '  %-10s %10s %10s %10s %10s %10s\n' "$n" "$(count "$f" recvmsg)" "$(count "$f" sendmsg)" \
            "$(count "$f" pselect6)" "$(count "$f" read)" "$(count "$f" write)"
    done
}

echo "strace -c -f, datagrams per process (counts, not rates)"
for layout in split one; do
    u=$(url "$port")
    one=()
    [ $layout = one ] && one=(--step-url "$u" --answer-url "$u")
    for i in 0 1; do
        traced robot$i build/maps/5x5/apq_robot "${KEY_ARGS[@]}" --id "$i" --init "$init" --seed 1 --lcm-url "$u" "${one[@]}" --quiet &
    done
    [ $layout = one ] && one+=(--records-url "$u")
    line=$(traced sim build/bin/apq_sim "${KEY_ARGS[@]}" --map maps/5x5.map --trials "$trials" --seed 1 --lcm-url "$u" "${one[@]}" \
           --progress 0 2>&1 | grep 'sim: done')
    wait
    steps=$(echo "$line" | sed -E 's/.* trials, ([0-9]+) steps in .*/\1/')
    resends=$(echo "$line" | sed -E 's/.*, ([0-9]+) re-sends.*/\1/')
    report "system: apq_sim + 2 apq_robot, 5x5 $init, $trials trials, $( [ $layout = one ] && echo 'every bus on one group/port' || echo 'a bus per direction (steps P, answers P+1, records P+2)'): $steps joint steps, $resends re-sends" sim robot0 robot1
done

for layout in one split; do
    args=()
    su=$(url $((port + 1)))
    [ $layout = split ] && args=(--answers-url "$(url $((port + 3)))")
    for i in 0 1; do traced answerer$i "$bare" --role answerer --id "$i" --steps-url "$su" "${args[@]}" & done
    line=$(traced publisher "$bare" --role publisher --rounds "$steps" --steps-url "$su" "${args[@]}")
    wait
    report "bare lockstep, $( [ $layout = one ] && echo 'one group/port' || echo 'a port per direction'): $steps rounds, $(echo "$line" | sed -E 's/.*, ([0-9]+) re-sends/\1/') re-sends" \
        publisher answerer0 answerer1
done
