# Makefile - builds, runs and tests the APQ robots and the grid simulator.
# `make help` lists the targets. Everything generated goes to build/.

.DEFAULT_GOAL := all
SHELL := /bin/bash

# ---- run options (also accepted by `make sim-run`) -------------------------
MAP          ?= 5x5
INIT         ?= both
TRIALS       ?= 20000
SEED         ?= 1
ALPHA0       ?= 0.5
ALPHA_DECAY  ?= 2000
EPSILON0     ?= 0.1
EPSILON_DECAY ?= 500
SAMPLE       ?= 4
EVAL_EVERY   ?= 50
STEP_CAP     ?= 2000
FOOTPRINT    ?= 0.4
STOP_WHEN_CONVERGED ?= 0
PORT         ?= 7667
# Built into each map's ROM heuristic (a change rebuilds the robot):
GAMMA        ?= 0.95
SUCCESS      ?= 0.9
REWARD_STEP  ?= -0.04

# ---- toolchain -------------------------------------------------------------
CC       ?= cc
VENV     := .venv
PY       := $(VENV)/bin/python
WARN     := -Wall -Wextra -Werror -Wshadow -Wpointer-arith -Wstrict-prototypes
CFLAGS   := -std=c11 -O2 -g $(WARN) $(EXTRA_CFLAGS)
# SANITIZE=1: everything built with AddressSanitizer and UBSan (make test SANITIZE=1).
ifeq ($(SANITIZE),1)
CFLAGS   += -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
export ASAN_OPTIONS ?= detect_leaks=1:allocator_may_return_null=1:abort_on_error=0
export UBSAN_OPTIONS ?= print_stacktrace=1:halt_on_error=1
endif
# The firmware core may not touch floating point: on x86-64 the compiler
# enforces it with -mgeneral-regs-only (any float use is a compile error).
ifeq ($(shell uname -m),x86_64)
CORE_FLAGS := -mgeneral-regs-only
endif
CCD_CFLAGS = $(shell pkg-config --cflags ccd)
CCD_LIBS   = $(shell pkg-config --libs ccd)
APT_PACKAGES := libccd-dev libcmocka-dev libglib2.0-dev pkg-config

MAPS       := $(basename $(notdir $(wildcard maps/*.map)))
LCM_TYPES  := $(basename $(notdir $(wildcard lcmtypes/*.lcm)))
LCM_C_SRC  := $(patsubst %,build/lcmtypes/c/%.c,$(LCM_TYPES))
LCM_C_OBJ  := $(patsubst %,build/obj/lcmtypes/%.o,$(LCM_TYPES))

# LCM comes from the pinned PyPI wheel in .venv; build/lcm.mk records where.
ifeq ($(filter help clean distclean,$(MAKECMDGOALS)),)
-include build/lcm.mk
endif
LCM_CFLAGS = -I$(LCM_SITE)/include -Ibuild/lcmtypes/c
LCM_LIBS   = -L$(LCM_SITE)/lib -Wl,-rpath,$(abspath $(LCM_SITE))/lib -llcm

.PHONY: all help deps apt-deps build bench sim-run test test-unit test-integration test-python clean FORCE

help: ## list the targets and the main options
	@echo "make targets:"
	@grep -hE '^[a-z][a-zA-Z0-9_-]*:.*## ' $(MAKEFILE_LIST) | sed -E 's/^([^:]+):.*## (.*)/\1\t\2/' | \
	  awk -F'\t' '{printf "  %-22s %s\n", $$1, $$2}' 
	@echo "options (make VAR=value): MAP=$(MAP) INIT=$(INIT) TRIALS=$(TRIALS) SEED=$(SEED) ALPHA0=$(ALPHA0)"
	@echo "  ALPHA_DECAY=$(ALPHA_DECAY) EPSILON0=$(EPSILON0) EPSILON_DECAY=$(EPSILON_DECAY) SAMPLE=$(SAMPLE)"
	@echo "  EVAL_EVERY=$(EVAL_EVERY) STEP_CAP=$(STEP_CAP) FOOTPRINT=$(FOOTPRINT) PORT=$(PORT)"
	@echo "  STOP_WHEN_CONVERGED=$(STOP_WHEN_CONVERGED) GAMMA=$(GAMMA) SUCCESS=$(SUCCESS) REWARD_STEP=$(REWARD_STEP)"

all: build ## build everything (simulator, one robot per map, tests)

# Every object depends on the compiler flags: this stamp changes only when
# they do (SANITIZE=1 on or off), and then everything is rebuilt.
build/.cflags: FORCE
	@mkdir -p build
	@echo '$(CC) $(CFLAGS) $(CORE_FLAGS)' | cmp -s - $@ || echo '$(CC) $(CFLAGS) $(CORE_FLAGS)' > $@

# ---- dependencies ------------------------------------------------------------
deps: build/lcm.mk ## install what is missing: Debian packages (apt-get) and .venv
	@true

apt-deps:
	@missing=$$(for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:" $$missing; \
	  if [ "$$(id -u)" != 0 ]; then echo "error: need root (or sudo) for apt-get install $$missing" >&2; exit 1; fi; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	fi

$(VENV)/.installed: host_tools/requirements.txt | apt-deps
	@echo "creating $(VENV) with host_tools/requirements.txt"
	@test -x $(PY) || python3 -m venv $(VENV)
	@$(PY) -m pip install -q --disable-pip-version-check -r host_tools/requirements.txt
	@touch $@

build/lcm.mk: $(VENV)/.installed
	@mkdir -p build
	@site=$$($(PY) -c 'import lcm, os; print(os.path.dirname(os.path.dirname(lcm.__file__)))') && \
	  test -f $$site/include/lcm/lcm.h && test -f $$site/lib/liblcm.so && \
	  echo "LCM_SITE := $$site" > $@

# ---- generated LCM types ---------------------------------------------------
build/lcmtypes/.stamp: $(wildcard lcmtypes/*.lcm) | build/lcm.mk
	@rm -rf build/lcmtypes && mkdir -p build/lcmtypes/c build/lcmtypes/python
	$(VENV)/bin/lcm-gen -c --c-cpath build/lcmtypes/c --c-hpath build/lcmtypes/c \
	  -p --ppath build/lcmtypes/python $(wildcard lcmtypes/*.lcm)
	@touch $@

$(LCM_C_SRC): build/lcmtypes/.stamp

build/obj/lcmtypes/%.o: build/lcmtypes/c/%.c build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -Wno-unused-parameter $(LCM_CFLAGS) -c $< -o $@

# ---- map-independent objects -----------------------------------------------
SIM_CORE := sim_map sim_collide sim_world sim_run sim_json sim_summary
SIM_CORE_OBJ := $(patsubst %,build/obj/sim/%.o,$(SIM_CORE))
INC := -Ifirmware -Ifirmware/host -Isim -Ifirmware/romgen

build/obj/sim/%.o: sim/%.c $(wildcard sim/*.h firmware/*.h) build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC) $(CCD_CFLAGS) -c $< -o $@

build/obj/firmware/rng.o: firmware/rng.c firmware/rng.h build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(CORE_FLAGS) -c $< -o $@

build/obj/host/%.o: firmware/host/%.c $(wildcard firmware/host/*.h) build/.cflags | build/lcmtypes/.stamp
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC) $(LCM_CFLAGS) -c $< -o $@

build/obj/romgen/%.o: firmware/romgen/%.c $(wildcard firmware/romgen/*.h sim/*.h) build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC) -c $< -o $@

build/bin/apq_romgen: build/obj/romgen/apq_romgen.o build/obj/romgen/heur.o $(SIM_CORE_OBJ) build/obj/firmware/rng.o
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $^ $(CCD_LIBS) -lm -o $@

build/bin/apq_sim: build/obj/sim/sim_main.o build/obj/host/proc_util.o build/obj/host/proc_fault.o build/obj/host/proc_lcm.o $(SIM_CORE_OBJ) build/obj/firmware/rng.o $(LCM_C_OBJ)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $^ $(CCD_LIBS) $(LCM_LIBS) -lm -o $@

build/obj/sim/sim_main.o: sim/sim_main.c build/.cflags | build/lcmtypes/.stamp
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC) $(LCM_CFLAGS) -c $< -o $@

# ---- one robot build per map -----------------------------------------------
# The ROM depends on the parameters baked into it; rom.params changes only
# when they do, so a new GAMMA/SUCCESS/REWARD_STEP rebuilds just that.
build/maps/%/rom.params: FORCE
	@mkdir -p $(@D)
	@echo "gamma=$(GAMMA) success=$(SUCCESS) reward_step=$(REWARD_STEP)" | cmp -s - $@ || \
	  echo "gamma=$(GAMMA) success=$(SUCCESS) reward_step=$(REWARD_STEP)" > $@

build/maps/%/apq_map_config.h build/maps/%/apq_rom.c: maps/%.map build/bin/apq_romgen build/maps/%/rom.params
	build/bin/apq_romgen --map $< --out build/maps/$* --gamma $(GAMMA) --success $(SUCCESS) --reward-step $(REWARD_STEP)

FW_CORE := apq apq_link
build/maps/%/obj/apq.o: firmware/apq.c $(wildcard firmware/*.h) build/maps/%/apq_map_config.h build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(CORE_FLAGS) -Ifirmware -Ibuild/maps/$* -c $< -o $@

build/maps/%/obj/apq_link.o: firmware/apq_link.c $(wildcard firmware/*.h) build/maps/%/apq_map_config.h build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(CORE_FLAGS) -Ifirmware -Ibuild/maps/$* -c $< -o $@

build/maps/%/obj/apq_rom.o: build/maps/%/apq_rom.c build/maps/%/apq_map_config.h build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(CORE_FLAGS) -Ifirmware -Ibuild/maps/$* -c $< -o $@

build/maps/%/obj/robot_main.o: firmware/host/robot_main.c $(wildcard firmware/*.h firmware/host/*.h) build/maps/%/apq_map_config.h build/.cflags | build/lcmtypes/.stamp
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC) -Ibuild/maps/$* $(LCM_CFLAGS) -c $< -o $@

# The core is checked, not reviewed: no heap and no floating point helpers.
build/maps/%/libapq_core.a: build/maps/%/obj/apq.o build/maps/%/obj/apq_link.o build/maps/%/obj/apq_rom.o build/obj/firmware/rng.o
	@bad=$$(nm -u $^ | grep -E '\b(malloc|calloc|realloc|free|__(add|sub|mul|div)[sdt]f3|__float[a-z]*|__fix[a-z]*)\b' || true); \
	  if [ -n "$$bad" ]; then echo "error: firmware core uses the heap or floating point: $$bad" >&2; exit 1; fi
	@rm -f $@ && ar rcs $@ $^

ROBOT_HOST_OBJ := build/obj/host/proc_util.o build/obj/host/proc_fault.o build/obj/host/proc_lcm.o
build/maps/%/obj/robot_store.o: firmware/host/robot_store.c firmware/host/robot_store.h $(wildcard firmware/*.h) build/maps/%/apq_map_config.h build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC) -Ibuild/maps/$* -c $< -o $@

build/maps/%/apq_robot: build/maps/%/obj/robot_main.o build/maps/%/obj/robot_store.o build/maps/%/libapq_core.a $(ROBOT_HOST_OBJ) $(LCM_C_OBJ)
	$(CC) $(CFLAGS) $^ $(LCM_LIBS) -lm -o $@

build/maps/%/obj/batch_main.o: sim/batch_main.c $(wildcard firmware/*.h sim/*.h) build/maps/%/apq_map_config.h build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC) -Ibuild/maps/$* -c $< -o $@

# The in-process batch runner: the same cores, no LCM, for fast sweeps.
build/maps/%/apq_batch: build/maps/%/obj/batch_main.o build/maps/%/libapq_core.a build/obj/host/proc_util.o $(SIM_CORE_OBJ)
	$(CC) $(CFLAGS) $^ $(CCD_LIBS) -lm -o $@

ROBOTS := $(patsubst %,build/maps/%/apq_robot,$(MAPS)) $(patsubst %,build/maps/%/apq_batch,$(MAPS))

build: deps build/bin/apq_sim build/bin/apq_romgen $(ROBOTS) ## build the simulator, the ROM generator and a robot per map

# ---- running ---------------------------------------------------------------
RUN_ARGS = --map $(MAP) --init $(INIT) --trials $(TRIALS) --seed $(SEED) --alpha0 $(ALPHA0) \
  --alpha-decay $(ALPHA_DECAY) --epsilon0 $(EPSILON0) --epsilon-decay $(EPSILON_DECAY) --sample $(SAMPLE) \
  --eval-every $(EVAL_EVERY) --step-cap $(STEP_CAP) --footprint $(FOOTPRINT) --success $(SUCCESS) \
  --reward-step $(REWARD_STEP) --stop-when-converged $(STOP_WHEN_CONVERGED) --port $(PORT)

sim-run: build ## run the 5x5 experiment (informed and uninformed) over LCM; results in runs/latest/
	PYTHONPATH=host_tools $(PY) -m apq_tools sim-run $(RUN_ARGS)

bench: build ## measure joint steps per second (batch runner per core, LCM processes)
	bench/bench.sh $(PORT)

clean: ## remove build/ (keeps .venv and runs/)
	rm -rf build

distclean: clean ## also remove .venv
	rm -rf $(VENV)

FORCE:

# Keep generated intermediates (ROM sources, objects) for inspection and speed.
.SECONDARY:

include tests/tests.mk
include tests/fuzz/fuzz.mk
include firmware/arm/arm.mk
include firmware/qstore.mk
include host_tools/paper.mk
