# bench/bench.mk - the benchmark's own programs. Included by the top-level
# Makefile; `make bench` runs bench/bench.sh.
#
#   make bench           joint steps/s: batch runner, the sparse against the dense
#                        Q store and the dense runner against a plain float
#                        baseline (23x23), LCM processes, and the lockstep
#                        comparison (bare C LCM lockstep in two layouts, the
#                        processes alone, the sim-run pipeline), the PettingZoo
#                        env against its C step (bench/env_bench.py); BENCH_REPS
#                        interleaved repetitions, medians with min-max
#   make bench-dask      only part 8: the cells on Dask (bench/dask_bench.py): a sweep on one
#                        loopback worker against two, the per-cell overhead against the plain loop
#   make bench-sig       the per-message cost of signing: a step_t (bench/sig_bench.c) and the
#                        serial link's messages, host ns and Cortex-M4 instructions under QEMU
#                        -icount (bench/serial_sig_bench.sh; both also part of make bench)
#   make bench-strace    datagrams received per process (strace -c -f), both
#                        layouts of the bare lockstep and the system (BENCH_STRACE_TRIALS)
# Options (environment or make VAR=...): BENCH_REPS (7), BENCH_TRIALS (5000),
# BENCH_ROUNDS (30000), BENCH_INIT (informed), BENCH_STRACE_TRIALS (2000),
# BENCH_STRACE_INIT (informed).

.PHONY: bench-strace bench-dask bench-sig sig-bench-arm-if-possible

bench-dask: build ## the cells on Dask: a sweep on one and on two loopback workers, the per-cell overhead (BENCH_REPS)
	PYTHONPATH=host_tools $(PY) bench/dask_bench.py --reps $(or $(BENCH_REPS),5)

# A benchmark, not part of the system: linked against LCM and the generated
# step_t/action_t only.
build/bench/lcm_lockstep: bench/lcm_lockstep.c build/obj/lcmtypes/apq_step_t.o build/obj/lcmtypes/apq_action_t.o build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(LCM_CFLAGS) $< build/obj/lcmtypes/apq_step_t.o build/obj/lcmtypes/apq_action_t.o $(LCM_LIBS) -o $@

bench: build/bench/lcm_lockstep

# The plain float implementation of the algorithm the dense batch runner is
# measured against (bench/float_baseline.c: the benchmark's, not a robot), and
# the sparse 23x23 batch runner it compares with the dense one.
FLOAT_BASELINE_OBJ = build/obj/proc/proc_util.o build/obj/proc/proc_params.o $(SIM_CORE_OBJ) build/obj/firmware/rng.o
build/bench/apq_float_baseline: bench/float_baseline.c $(FLOAT_BASELINE_OBJ) build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC_ALL) $(DEPFLAGS) $< $(FLOAT_BASELINE_OBJ) \
	  $(CCD_LIBS) -lm -o $@

bench: build/bench/apq_float_baseline build/maps-sparse/23x23/apq_batch

bench-strace: build build/bench/lcm_lockstep ## count the datagrams each process receives (strace -c -f), both layouts
	bench/strace_count.sh $(PORT)

# The N-robot joint search's benchmark (bench/mapf_bench.c: generated maps,
# the benchmark's own; not part of the system).
MAPF_BENCH_OBJ = build/obj/proc/proc_util.o build/obj/proc/proc_params.o $(SIM_CORE_OBJ) build/obj/firmware/rng.o
build/bench/apq_mapf_bench: bench/mapf_bench.c $(MAPF_BENCH_OBJ) build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC_ALL) $(DEPFLAGS) $< $(MAPF_BENCH_OBJ) $(CCD_LIBS) -lm -o $@

bench: build/bench/apq_mapf_bench

# The world's own step rate through sim_env.h, in C (bench/env_step.c), linked
# against the library apq_tools.env loads: bench/env_bench.py's floor.
build/bench/apq_env_step: bench/env_step.c build/lib/libapq_world.so build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC_ALL) $(DEPFLAGS) $< -Lbuild/lib -Wl,-rpath,$(abspath build/lib) -lapq_world -o $@

bench: build/bench/apq_env_step

# The host cost of a step message's signature and its check (bench/sig_bench.c).
build/bench/apq_sig_bench: bench/sig_bench.c $(SIG_OBJ) build/obj/lcmtypes/apq_step_t.o build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -Ifirmware $(LCM_CFLAGS) $(DEPFLAGS) $< $(SIG_OBJ) build/obj/lcmtypes/apq_step_t.o $(LCM_LIBS) -o $@

bench: build/bench/apq_sig_bench

# Signing's per-message cost on the serial link (issue 18): the host's
# (bench/serial_sig_bench.c, the codec and signing objects the bridge links)
# and the Cortex-M4's (the image firmware/arm/sig_bench_arm.c under QEMU
# -icount, arm.mk's SIG_BENCH_ELF).
build/bench/apq_serial_sig_bench: bench/serial_sig_bench.c $(FRAME_HOST_OBJ) $(SIG_OBJ) build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -Ifirmware $(DEPFLAGS) $< $(FRAME_HOST_OBJ) $(SIG_OBJ) -o $@

sig-bench-arm-if-possible:
	@$(MAKE) -s $(SIG_BENCH_ELF) >/dev/null 2>&1 || echo "bench: no ARM signing benchmark image (the ARM toolchain is missing); its lines will be skipped"

bench: build/bench/apq_serial_sig_bench sig-bench-arm-if-possible
bench-sig: build/bench/apq_sig_bench build/bench/apq_serial_sig_bench sig-bench-arm-if-possible ## the per-message cost of signing: a step_t and the serial messages on the host (ns), the serial messages on the Cortex-M4 (instructions, QEMU -icount)
	build/bench/apq_sig_bench
	bench/serial_sig_bench.sh
