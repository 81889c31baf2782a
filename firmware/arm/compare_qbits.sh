#!/usr/bin/env bash
# compare_qbits.sh SEEDS TRIALS "MAPS" - learning with 16- and 32-bit Q tables.
# Runs the batch runner of each width (build/maps/<map>/apq_batch and
# build/maps-q16/<map>/apq_batch) on the same seeds with the Makefile's
# default parameters, both inits, and prints per build the mean and the
# per-seed states explored and trials to the equilibrium (converged_trial:
# the first evaluation after which every later one was solved; -1 = never).
set -euo pipefail
seeds=${1:-1-10}
trials=${2:-20000}
maps=${3:-"5x5 23x23"}
printf '%-6s %-10s %3s %10s %12s %12s  %s\n' map init Q states conv_mean not_conv "per seed (states/converged_trial)"
for m in $maps; do
  for init in informed uninformed; do
    for q in 32 16; do
      dir=build/maps; [ "$q" = 16 ] && dir=build/maps-q16
      "$dir/$m/apq_batch" --map "maps/$m.map" --seeds "$seeds" --init "$init" --trials "$trials" 2>/dev/null |
        sort -n | awk -v m="$m" -v i="$init" -v q="$q" '
          { split($3, s, "/"); n++; st += s[1]; per = per sprintf(" %s/%s", s[1], $4)
            if ($4 >= 0) { c++; cs += $4 } else { nc++ } }
          END { printf "%-6s %-10s %3s %10.1f %12s %12d %s\n", m, i, q, st / n,
                (c ? sprintf("%.1f", cs / c) : "-"), nc, per }'
    done
  done
done
