#!/usr/bin/env bash
# bench/lockstep.sh - the lockstep comparison of `make bench` (run by bench.sh):
#   bare      the bare C LCM lockstep (bench/lcm_lockstep.c: one publisher,
#             two answerers, step_t/action_t), in two layouts: one group/port
#             for everything and a port per direction;
#   alone     the processes alone: apq_sim and two apq_robot, nothing else
#             listening, on the run's three buses (steps P, answers P+1,
#             records P+2: the port-per-direction layout);
#   alone_one the same processes with every bus on one URL (--step-url,
#             --answer-url, --records-url all the same: the one-group/port
#             layout, as before issue 11's phase 2);
#   alone_unsigned  the processes alone, a bus per direction, unsigned
#             (--insecure, no key): every other process run here is signed
#             (bench/key.sh), so signed / unsigned is the signatures' cost
#             (issue 18's goal: >= 0.9);
#   simrun    the `make sim-run` pipeline (python -m apq_tools sim-run: the
#             same processes, the simulator writing the records log), one init.
# BENCH_REPS interleaved repetitions (the order rotates each time), then the
# median and min-max of each, and of the ratios taken within each repetition
# (the machine is shared: neighbouring measurements share its load).
# Usage: bench/lockstep.sh [PORT]   uses PORT .. PORT+8
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/key.sh
port=${1:-7699}
reps=${BENCH_REPS:-7}
trials=${BENCH_TRIALS:-5000}
rounds=${BENCH_ROUNDS:-30000}
init=${BENCH_INIT:-informed}
map=5x5
py=.venv/bin/python
bare=build/bench/lcm_lockstep
group=239.255.76.67
url() { echo "udpm://$group:$1?ttl=0"; }
work=$(mktemp -d "${TMPDIR:-/tmp}/apq-bench.XXXXXX")
trap 'rm -rf "$work"' EXIT
results=$work/results.txt

bare_run() { # rep layout(one|split)
    local su au args=()
    su=$(url "$port")
    if [ "$2" = split ]; then au=$(url $((port + 1))); args=(--answers-url "$au"); fi
    for i in 0 1; do "$bare" --role answerer --id "$i" --steps-url "$su" "${args[@]}" & done
    local line
    line=$("$bare" --role publisher --rounds "$rounds" --steps-url "$su" "${args[@]}")
    wait
    echo "$1 bare_$2 $(echo "$line" | sed -E 's/.* = ([0-9]+) rounds\/s.*/\1/')" >> "$results"
}

alone_run() { # rep layout(split|one) [unsigned]
    local u line one=() keys=("${KEY_ARGS[@]}")
    [ "${3:-}" = unsigned ] && keys=(--insecure)
    if [ "$2" = one ]; then
        u=$(url $((port + 5)))
        one=(--step-url "$u" --answer-url "$u")
    else
        u=$(url $((port + 2)))
    fi
    for i in 0 1; do build/maps/$map/apq_robot "${keys[@]}" --id "$i" --init "$init" --seed 1 --lcm-url "$u" "${one[@]}" --quiet & done
    [ "$2" = one ] && one+=(--records-url "$u")
    line=$(build/bin/apq_sim "${keys[@]}" --map maps/$map.map --trials "$trials" --seed 1 --lcm-url "$u" "${one[@]}" --progress 0 2>&1 | grep 'sim: done')
    wait
    local kind=alone
    [ "$2" = one ] && kind=alone_one
    [ "${3:-}" = unsigned ] && kind=alone_unsigned
    record "$1" "$kind" "$line"
}

# The simulator's closing line gives joint steps/s and lockstep rounds/s (a
# round: one step message answered by both robots; a trial's start and end
# are rounds without a joint step, so rounds/s is what compares with the
# bare lockstep's rounds/s).
record() { # rep kind line
    echo "$1 $2 $(echo "$3" | sed -E 's/.*\(([0-9]+) steps\/s\).*/\1/')" >> "$results"
    echo "$1 ${2}_rounds $(echo "$3" | sed -E 's/.*\(([0-9]+) rounds\/s\).*/\1/')" >> "$results"
}

simrun_run() { # rep
    local out=$work/simrun-$1
    PYTHONPATH=host_tools $py -m apq_tools sim-run --map $map --init "$init" --trials "$trials" --seed 1 \
        --port $((port + 6)) --out "$out" > "$work/simrun-$1.log" 2>&1 ||
        { echo "sim-run failed:" >&2; tail -5 "$work/simrun-$1.log" >&2; exit 1; }
    record "$1" simrun "$(grep 'sim: done' "$out/latest/$init.sim.stderr")"
}

kinds=(bare_one bare_split alone alone_one alone_unsigned simrun)
# BENCH_LOCKSTEP_KINDS: a subset (e.g. "alone alone_unsigned": the signing cost alone)
[ -n "${BENCH_LOCKSTEP_KINDS:-}" ] && read -r -a kinds <<< "$BENCH_LOCKSTEP_KINDS"
echo "lockstep comparison: $map $init, $trials trials (processes, sim-run), bare lockstep $rounds rounds;"
echo "  $reps interleaved repetitions, median [min - max]"
for ((r = 0; r < reps; r++)); do
    for ((k = 0; k < ${#kinds[@]}; k++)); do
        kind=${kinds[$(((k + r) % ${#kinds[@]}))]}
        case $kind in
            bare_one) bare_run "$r" one ;;
            bare_split) bare_run "$r" split ;;
            alone) alone_run "$r" split ;;
            alone_one) alone_run "$r" one ;;
            alone_unsigned) alone_run "$r" split unsigned ;;
            simrun) simrun_run "$r" ;;
        esac
    done
done
$py - "$results" <<'EOF'
import statistics, sys
from collections import defaultdict

by_rep = defaultdict(dict)
for line in open(sys.argv[1]):
    rep, kind, value = line.split()
    by_rep[int(rep)][kind] = float(value)
names = {"bare_one": "bare C LCM lockstep, one group/port (rounds/s)",
         "bare_split": "bare C LCM lockstep, a port per direction (rounds/s)",
         "alone": "apq_sim + 2 apq_robot, a bus per direction, signed (steps/s)",
         "alone_rounds": "  the same in lockstep rounds/s",
         "alone_one": "apq_sim + 2 apq_robot, every bus on one port (steps/s)",
         "alone_one_rounds": "  the same in lockstep rounds/s",
         "alone_unsigned": "apq_sim + 2 apq_robot, a bus per direction, unsigned (--insecure) (steps/s)",
         "alone_unsigned_rounds": "  the same in lockstep rounds/s",
         "simrun": "make sim-run pipeline, records log by apq_sim (steps/s)",
         "simrun_rounds": "  the same in lockstep rounds/s"}

def spread(values, fmt):
    return f"{fmt(statistics.median(values)):>8} [{fmt(min(values))} - {fmt(max(values))}]"

for kind, name in names.items():
    if any(kind not in r for r in by_rep.values()):
        continue  # not measured (BENCH_LOCKSTEP_KINDS)
    print(f"  {name:<68} {spread([r[kind] for r in by_rep.values()], lambda v: f'{v:,.0f}')}")
print("  ratios within each repetition, median [min - max]:")
for num, den, what in (("simrun", "alone", "sim-run pipeline / processes alone, steps/s (goal >= 0.8)"),
                       ("alone", "bare_split", "processes steps/s / bare rounds/s, port per direction (goal >= 0.8)"),
                       ("alone_rounds", "bare_split", "processes / bare lockstep, rounds/s, port per direction"),
                       ("alone_one_rounds", "bare_one", "processes / bare lockstep, rounds/s, one port"),
                       ("alone", "alone_one", "processes: a bus per direction / one port, steps/s"),
                       ("bare_split", "bare_one", "bare lockstep: port per direction / one port"),
                       ("alone", "alone_unsigned", "processes signed / unsigned, steps/s (goal >= 0.9)")):
    if any(num not in r or den not in r for r in by_rep.values()):
        continue
    ratios = [r[num] / r[den] for r in by_rep.values()]
    print(f"  {what:<68} {spread(ratios, lambda v: f'{v:.2f}')}")
EOF
