#!/usr/bin/env bash
# bench/resend.sh - the re-send timer under loss (run by bench.sh; issue 17 part 6):
#   lossless    apq_sim + 2 apq_robot, 5x5 informed, the adaptive timer (no --resend-ms)
#   lossy       the same with --drop-rate 0.1 on every process (the simulator
#               and both robots drop each protocol message they send or
#               receive with probability 0.1)
#   lossy_fixed the lossy run with --resend-ms 0.3, a fixed interval (the
#               best one found by hand before the adaptive timer)
# BENCH_RESEND_REPS interleaved repetitions (the order rotates), medians
# with min-max, and the ratio lossy / lossless within each repetition (goal
# >= 0.25). Then, where the kernel has netem, a run on a loopback with 20 ms
# of added delay in a private network namespace: the share of spurious
# re-sends (goal < 1%).
# Usage: bench/resend.sh [PORT]   uses PORT .. PORT+2
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/key.sh
port=${1:-7699}
reps=${BENCH_RESEND_REPS:-3}
trials=${BENCH_RESEND_TRIALS:-3000}
py=.venv/bin/python
work=$(mktemp -d "${TMPDIR:-/tmp}/apq-resend.XXXXXX")
trap 'rm -rf "$work"' EXIT
results=$work/results.txt

# One run: the simulator's two closing lines (sim: done, sim: re-send timer).
system_run() { # url trials extra-args...
    local url=$1 n=$2
    shift 2
    for i in 0 1; do
        build/maps/5x5/apq_robot "${KEY_ARGS[@]}" --id "$i" --init informed --seed 1 --lcm-url "$url" --quiet \
            --fault-seed $((i + 7)) "$@" &
    done
    local sim_args=()
    for a in "$@"; do sim_args+=("$a"); done
    build/bin/apq_sim "${KEY_ARGS[@]}" --map maps/5x5.map --trials "$n" --seed 1 --lcm-url "$url" --progress 0 \
        "${sim_args[@]}" ${RESEND_SIM_EXTRA:-} 2>&1 | grep -E '^sim: (done|re-send timer)'
    wait
}

one() { # rep kind
    local url="udpm://239.255.76.67:${port}?ttl=0" out
    case $2 in
        lossless) out=$(system_run "$url" "$trials") ;;
        lossy) out=$(system_run "$url" "$trials" --drop-rate 0.1) ;;
        lossy_fixed) out=$(RESEND_SIM_EXTRA="--resend-ms 0.3" system_run "$url" "$trials" --drop-rate 0.1) ;;
    esac
    local done_line timer_line
    done_line=$(echo "$out" | grep '^sim: done')
    timer_line=$(echo "$out" | grep '^sim: re-send timer')
    echo "$1 $2 $(echo "$done_line" | sed -E 's/.*\(([0-9]+) steps\/s\).*/\1/') \
$(echo "$timer_line" | sed -E 's/.*; ([0-9]+) re-sends, ([0-9]+) spurious.*/\1 \2/') \
$(echo "$done_line" | sed -E 's/.*Q checksums ([0-9a-f]+) ([0-9a-f]+);.*/\1\/\2/')" >> "$results"
}

kinds=(lossless lossy lossy_fixed)
echo "re-send timer: 5x5 informed, $trials trials, seed 1; $reps interleaved repetitions, median [min - max]"
for ((r = 0; r < reps; r++)); do
    for ((k = 0; k < ${#kinds[@]}; k++)); do one "$r" "${kinds[$(((k + r) % ${#kinds[@]}))]}"; done
done
$py - "$results" <<'EOF'
import statistics, sys
from collections import defaultdict

by_rep = defaultdict(dict)
for line in open(sys.argv[1]):
    rep, kind, sps, resends, spurious, sums = line.split()
    by_rep[int(rep)][kind] = (float(sps), int(resends), int(spurious), sums)
names = {"lossless": "lossless, adaptive timer",
         "lossy": "--drop-rate 0.1 on every process, adaptive timer",
         "lossy_fixed": "--drop-rate 0.1 on every process, --resend-ms 0.3 (fixed)"}

def spread(values, fmt):
    return f"{fmt(statistics.median(values)):>8} [{fmt(min(values))} - {fmt(max(values))}]"

for kind, name in names.items():
    rows = [r[kind] for r in by_rep.values()]
    sps = spread([x[0] for x in rows], lambda v: f"{v:,.0f}")
    res = statistics.median(x[1] for x in rows)
    spu = statistics.median(x[2] for x in rows)
    print(f"  {name:<58} {sps} steps/s; median {res:,.0f} re-sends, {spu:,.0f} spurious")
sums = {x[3] for r in by_rep.values() for x in r.values()}
print(f"  Q checksums of every run: {', '.join(sorted(sums))}" + ("" if len(sums) == 1 else "  DIFFER"))
print("  ratios within each repetition, median [min - max]:")
for num, den, what in (("lossy", "lossless", "lossy / lossless, adaptive timer (goal >= 0.25)"),
                       ("lossy", "lossy_fixed", "lossy: adaptive / fixed 0.3 ms")):
    print(f"  {what:<58} {spread([r[num][0] / r[den][0] for r in by_rep.values()], lambda v: f'{v:.2f}')}")
if len(sums) != 1:
    sys.exit("resend.sh: the runs' Q checksums differ")
EOF

# 20 ms of added delay: netem on the loopback of a private network namespace.
netem_trials=${BENCH_RESEND_NETEM_TRIALS:-100}
if unshare -rn bash -c 'tc qdisc add dev lo root netem delay 20ms' 2>/dev/null; then
    out=$(unshare -rn bash -c 'ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo &&
        tc qdisc add dev lo root netem delay 20ms && "$@"' _ bash -c "$(declare -f system_run); system_run \
        'udpm://239.255.76.67:${port}?ttl=0' $netem_trials --drop-rate 0.1")
    echo "  20 ms added delay (netem on a namespace's loopback), --drop-rate 0.1, $netem_trials trials:"
    echo "$out" | sed 's/^/    /'
    echo "$out" | grep '^sim: re-send timer' | sed -E 's/.*; ([0-9]+) re-sends, ([0-9]+) spurious.*/\1 \2/' |
        awk '{printf "    spurious re-sends: %d of %d (%.2f%%; goal < 1%%)\n", $2, $1, $1 ? 100 * $2 / $1 : 0}'
else
    echo "  20 ms added delay: skipped, no netem here (tc qdisc ... netem fails: the kernel has no sch_netem);"
    echo "  the 20 ms link is tests/unit/test_sim_session.c's (test_the_adaptive_timer_on_a_20_ms_link_...)"
fi
