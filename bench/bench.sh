#!/usr/bin/env bash
# bench/bench.sh - joint steps per second, the figures bench/README.md quotes.
#  1. the in-process batch runner on one core (--jobs 1), 5x5 and 23x23;
#  2. the sparse Q store against the dense one (QSTORE=sparse), 23x23 informed
#     and uninformed, and the dense runner against the plain float baseline
#     (bench/float_baseline.c), 23x23 uninformed: interleaved repetitions
#     (BENCH_REPS, default 5), medians and spread (bench/interleave.py);
#  3. the three LCM processes (simulator + two robots) in lockstep on 5x5;
#  4. the joint optimum of a map (apq_joint, solved at every world init): the
#     search as run, and the same over every reachable joint state (--full);
#     the optimum V* of the stochastic team game (apq_joint --stochastic, the
#     heuristic search of sim/sim_game.h) on 23x23 and 31x31 and on open grids
#     of those sizes with the robots crossing corner to corner, with the share
#     of the joint states the search touched; the N-robot joint optimum
#     (bench/mapf_bench.c: 4 robots on generated 32x32 maps, 20% obstacles);
#  5. the host cost of a step message's signature and its check
#     (bench/sig_bench.c), and the lockstep comparison (bench/lockstep.sh): a
#     bare C LCM lockstep in two layouts, the processes alone in the same two
#     layouts, signed (every process here has the benchmark's key,
#     bench/key.sh) and unsigned (--insecure), and the sim-run pipeline,
#     interleaved repetitions, medians with min-max and the ratios between them;
#  6. the re-send timer under loss (bench/resend.sh): lossless against
#     --drop-rate 0.1 on every process, interleaved, and a 20 ms link where
#     the kernel has netem;
#  7. (after 2) the world as a PettingZoo env (apq_tools.env, bench/env_bench.py):
#     ParallelEnv.step, its bare ctypes call, sim_env_step in C and the batch
#     runner on 5x5, interleaved, and the binding's overhead per step.
#  8. the cells on Dask (bench/dask_bench.py, also `make bench-dask`): a sweep's
#     wall time on one loopback worker against two, the per-cell overhead.
#  9. signing's per-message cost on the serial link's messages (bench/serial_sig_bench.sh):
#     host ns, and Cortex-M4 instructions under QEMU -icount.
# Usage: bench/bench.sh [PORT]   (run by `make bench`; uses PORT .. PORT+8; BENCH_REPS=N)
set -euo pipefail
cd "$(dirname "$0")/.."
. bench/key.sh
port=${1:-7699}
export REPS=${BENCH_REPS:-${REPS:-5}}  # bench/interleave.py's repetitions, as lockstep.sh's
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
echo "commit:  $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
batch() { # map init seeds trials
    build/maps/$1/apq_batch --map maps/$1.map --init $2 --seeds $3 --trials $4 --jobs 1 |
        awk -v what="batch, 1 core, $1 $2, seeds $3 x $4 trials" \
            '{s += $8; t += $8 / $9} END {printf "%-55s %10d joint steps in %6.2f s = %5.2f M steps/s\n", what, s, t, s / t / 1e6}'
}
batch 5x5 uninformed 1-10 20000
batch 5x5 informed 1-10 20000
batch 23x23 uninformed 1-3 3000
batch 23x23 informed 1-10 20000
# The Q stores and the float baseline, each pair interleaved (bench/interleave.py).
# "wall" is the runners' own figure (the step loop); "cpu" counts the whole
# process (start, table initialisation, final checksums) in user+system time.
b23() { echo "$1/23x23/apq_batch --map maps/23x23.map --jobs 1 ${*:2}"; }
python3 bench/interleave.py --label "23x23 informed, seeds 1-10 x 20000 trials, 1 core: sparse vs dense store" \
    sparse "$(b23 build/maps-sparse --init informed --seeds 1-10 --trials 20000)" \
    dense "$(b23 build/maps --init informed --seeds 1-10 --trials 20000)"
python3 bench/interleave.py --label "23x23 uninformed, seed 1 x 1000 trials, 1 core: sparse (512 slots, full) vs dense" \
    sparse "$(b23 build/maps-sparse --init uninformed --seeds 1 --trials 1000)" \
    dense "$(b23 build/maps --init uninformed --seeds 1 --trials 1000)"
python3 bench/interleave.py --label "23x23 uninformed, seeds 1-2 x 1500 trials, 1 core: dense runner vs plain float baseline" \
    dense "$(b23 build/maps --init uninformed --seeds 1-2 --trials 1500)" \
    "float baseline" "build/bench/apq_float_baseline --map maps/23x23.map --seeds 1-2 --trials 1500"
# The world as a PettingZoo env against its C step and the batch runner (bench/env_bench.py).
.venv/bin/python bench/env_bench.py --reps "$REPS"
joint() { # map
    build/bin/apq_joint --map maps/$1.map --full | awk -v m="$1" '
        /joint states, footprint/ {states = $(NF - 4)}
        /^search:/ {t = $8; tc = $10}
        /^full search:/ {n = $3; f = $7; fc = $9}
        END {printf "joint optimum, %s (%s joint states): %.3f s (%.3f CPU) as run; full search, %s states: %.3f s (%.3f CPU)\n", m, states, t, tc, n, f, fc}'
}
joint 23x23
joint 31x31
stochastic() { # map-file
    build/bin/apq_joint --map "$1" --stochastic --json | python3 -c '
import json, sys
s = json.load(sys.stdin)["stochastic"]
print("stochastic optimum, %-22s V* %.6f: %6d of %d joint states touched (%.2f%%), %.3f s (%.3f CPU)" % (
    sys.argv[1], s["v_opt"], s["states_touched"], s["states_total"], 100 * s["share_touched"], s["seconds"],
    s["cpu_seconds"]))' "$(basename "$1" .map)"
}
# Open n x n grids, A in the north-west corner bound for the south-east, B
# in the north-east bound for the south-west: the paths must cross.
cross_map() { # n
    mkdir -p build/bench
    python3 -c '
import sys
n = int(sys.argv[1])
g = [["."] * n for _ in range(n)]
g[0][0], g[n - 1][n - 1], g[0][n - 1], g[n - 1][0] = "A", "a", "B", "b"
print("; open grid, the robots crossing corner to corner (bench/bench.sh)")
print("\n".join("".join(r) for r in g))' "$1" > "build/bench/cross$1.map"
}
cross_map 23
cross_map 31
for m in maps/23x23.map maps/31x31.map build/bench/cross23.map build/bench/cross31.map; do stochastic "$m"; done
# The N-robot joint optimum (sim/sim_mapf.h, bench/mapf_bench.c): 4 robots on
# generated 32x32 maps with 20% obstacles (issue 17's goal: within 10 s),
# starts and goals anywhere, and all of them in the central 8x8 block (the
# robots in each other's way); the median time with [min - max].
build/bench/apq_mapf_bench --instances 15 --layout random | tail -1
build/bench/apq_mapf_bench --instances 30 --layout centre | tail -1
# and the shipped MovingAI map of that kind, random-32-32-20, its scenario's
# agents four at a time (bench/mapf_movingai.py)
python3 bench/mapf_movingai.py --groups 25 | tail -1
url="udpm://239.255.76.67:${port}?ttl=0"
for i in 0 1; do build/maps/5x5/apq_robot "${KEY_ARGS[@]}" --id $i --init uninformed --seed 1 --lcm-url "$url" --quiet & done
line=$(build/bin/apq_sim "${KEY_ARGS[@]}" --map maps/5x5.map --trials 5000 --seed 1 --lcm-url "$url" --progress 0 2>&1 | grep 'sim: done')
wait
echo "$line" | sed -E 's/.*: ([0-9]+) trials, ([0-9]+) steps in ([0-9.]+) s \(([0-9]+) steps\/s\).*/LCM, 3 processes, 5x5 uninformed, \1 trials                \2 joint steps in \3 s = \4 steps\/s/'
faults="--drop-rate 0.2 --dup-rate 0.1"
for i in 0 1; do build/maps/5x5/apq_robot "${KEY_ARGS[@]}" --id $i --init uninformed --seed 1 --lcm-url "$url" --quiet $faults & done
line=$(build/bin/apq_sim "${KEY_ARGS[@]}" --map maps/5x5.map --trials 500 --seed 1 --lcm-url "$url" --progress 0 $faults --resend-ms 0.3 2>&1 | grep 'sim: done')
wait
echo "$line" | sed -E 's/.*: ([0-9]+) trials, ([0-9]+) steps in ([0-9.]+) s \(([0-9]+) steps\/s\), .* ([0-9]+) re-sends.*/LCM, 20% drops + 10% dups each way, \1 trials         \2 joint steps in \3 s = \4 steps\/s (\5 re-sends)/'
# 3. the same run with robot 1 the Cortex-M4 image under QEMU behind the serial
#    bridge (make qemu-robot), beside the host robots on the same 200 trials.
qemu_run() { # robot1 command...
    build/maps/5x5/apq_robot "${KEY_ARGS[@]}" --id 0 --init uninformed --seed 1 --lcm-url "$url" --quiet &
    "$@" "${KEY_ARGS[@]}" --id 1 --init uninformed --seed 1 --lcm-url "$url" --quiet &
    build/bin/apq_sim "${KEY_ARGS[@]}" --map maps/5x5.map --trials 200 --seed 1 --lcm-url "$url" --progress 0 2>&1 | grep 'sim: done'
    wait
}
fmt() { sed -E "s/.*: ([0-9]+) trials, ([0-9]+) steps in ([0-9.]+) s \(([0-9]+) steps\/s\).*/$1, \1 trials  \2 joint steps in \3 s = \4 steps\/s/"; }
image=build/arm/5x5/apq_robot_uart.elf
if [ -x build/bin/apq_bridge ] && [ -f "$image" ] && command -v qemu-system-arm >/dev/null; then
    qemu_run build/maps/5x5/apq_robot | fmt "LCM, 3 processes (host robots), 5x5 uninformed"
    qemu_run build/bin/apq_bridge --image "$image" | fmt "LCM, host robot 0 + QEMU robot 1 (serial bridge), 5x5 uninformed"
else
    echo "LCM with a QEMU robot: skipped (needs build/bin/apq_bridge, $image and qemu-system-arm: make qemu-robot)"
fi
build/bench/apq_sig_bench
bench/lockstep.sh "$port"
bench/resend.sh "$port"
# 8. the cells of make paper and of sweeps on Dask (bench/dask_bench.py): a sweep on one loopback worker
#    against two, and the Dask path's overhead per cell against the plain loop, interleaved
PYTHONPATH=host_tools .venv/bin/python bench/dask_bench.py --reps "$REPS"
# 9. signing's per-message cost on the serial link's messages
bench/serial_sig_bench.sh
