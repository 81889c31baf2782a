# Makefile - builds, runs and tests the APQ robots and the grid simulator.
# `make help` lists the targets. Everything generated goes to build/.

.DEFAULT_GOAL := all
SHELL := /bin/bash

# ---- run options (also accepted by `make sim-run`) -------------------------
# MAP, INIT, TRIALS, SEED, ALPHA0, ..., GAMMA, SUCCESS, REWARD_STEP (the last
# three built into each map's ROM: a change rebuilds the robot), PORT: their
# defaults come from the parameter table (firmware/host/proc_params.c), as
# `VAR ?= value` lines in build/apq_params.mk; `make help` lists them. GNU
# make remakes an included makefile first and restarts, so they are set
# before any rule needs them; make clean needs none.
ifneq ($(if $(MAKECMDGOALS),$(filter-out clean distclean,$(MAKECMDGOALS)),all),)
-include build/apq_params.mk
endif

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
ifneq ($(if $(MAKECMDGOALS),$(filter-out help clean distclean,$(MAKECMDGOALS)),all),)
-include build/lcm.mk
endif
LCM_CFLAGS = -I$(LCM_SITE)/include -Ibuild/lcmtypes/c
LCM_LIBS   = -L$(LCM_SITE)/lib -Wl,-rpath,$(abspath $(LCM_SITE))/lib -llcm

.PHONY: all help deps apt-deps build bench sim-run test test-unit test-integration test-python clean FORCE

help: ## list the targets and the main options
	@echo "make targets:"
	@grep -hE '^[a-z][a-zA-Z0-9_-]*:.*## ' $(MAKEFILE_LIST) | sed -E 's/^([^:]+):.*## (.*)/\1\t\2/' | \
	  awk -F'\t' '{printf "  %-22s %s\n", $$1, $$2}' 
	@echo "options (make VAR=value), defaults from the parameter table (firmware/host/proc_params.c):"
	@printf '  %-28s %s\n' $(foreach v,$(APQ_PARAM_VARS),'$(v)=$($(v))' '$(APQ_HELP.$(v))')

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

# ---- the parameter table ---------------------------------------------------
# build/bin/apq_params writes the table as build/apq_params.mk (included
# above) and build/apq_params.json (the Python tools). It needs only a C
# compiler, so the Makefile can remake it before it knows anything else.
# Each output compiles the tool itself (a second): after `make clean build`
# the json is made after the clean, from a tool make already saw up to date.
PARAMS_SRC := firmware/host/params_main.c firmware/host/proc_params.c firmware/host/proc_util.c
PARAMS_DEPS := $(PARAMS_SRC) $(wildcard firmware/host/*.h sim/*.h firmware/*.h)
PARAMS_TOOL = mkdir -p build/bin && $(CC) $(CFLAGS) $(INC) $(PARAMS_SRC) -lm -o build/bin/apq_params

build/apq_params.mk: $(PARAMS_DEPS)
	$(PARAMS_TOOL)
	build/bin/apq_params --mk $@

build/apq_params.json: $(PARAMS_DEPS)
	$(PARAMS_TOOL)
	build/bin/apq_params --json $@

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
SIM_CORE := sim_map sim_collide sim_world sim_joint sim_run sim_json sim_summary
SIM_CORE_OBJ := $(patsubst %,build/obj/sim/%.o,$(SIM_CORE))
INC := -Ifirmware -Ifirmware/host -Isim -Ifirmware/romgen

build/obj/sim/%.o: sim/%.c $(wildcard sim/*.h firmware/*.h firmware/host/*.h) build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC) $(CCD_CFLAGS) -c $< -o $@

build/obj/firmware/rng.o: firmware/rng.c firmware/rng.h build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(CORE_FLAGS) -c $< -o $@

build/obj/host/%.o: firmware/host/%.c $(wildcard firmware/host/*.h) build/.cflags | build/lcmtypes/.stamp
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC) $(LCM_CFLAGS) -c $< -o $@

build/obj/romgen/%.o: firmware/romgen/%.c $(wildcard firmware/romgen/*.h sim/*.h firmware/host/*.h) build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC) -c $< -o $@

build/bin/apq_romgen: build/obj/romgen/apq_romgen.o build/obj/romgen/heur.o build/obj/host/proc_params.o build/obj/host/proc_util.o $(SIM_CORE_OBJ) build/obj/firmware/rng.o
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $^ $(CCD_LIBS) -lm -o $@

build/bin/apq_sim: build/obj/sim/sim_main.o build/obj/sim/sim_link.o build/obj/host/proc_util.o build/obj/host/proc_fault.o build/obj/host/proc_lcm.o $(SIM_CORE_OBJ) build/obj/firmware/rng.o $(LCM_C_OBJ)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $^ $(CCD_LIBS) $(LCM_LIBS) -lm -o $@

# The joint optimum of a map (sim_joint.h) and its timing, for make bench.
build/bin/apq_joint: build/obj/sim/joint_main.o build/obj/host/proc_util.o $(SIM_CORE_OBJ) build/obj/firmware/rng.o
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $^ $(CCD_LIBS) -lm -o $@

build/obj/sim/sim_main.o: sim/sim_main.c $(wildcard sim/*.h firmware/*.h firmware/host/*.h) build/.cflags build/lcmtypes/.stamp
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC) $(LCM_CFLAGS) -c $< -o $@

# ---- one robot build per map -----------------------------------------------
# The ROM depends on the parameters baked into it; rom.params changes only
# when they do, so a new GAMMA/SUCCESS/REWARD_STEP rebuilds just that.
build/maps/%/rom.params: FORCE
	@mkdir -p $(@D)
	@echo "$(APQ_ROM_ARGS)" | cmp -s - $@ || echo "$(APQ_ROM_ARGS)" > $@

build/maps/%/apq_map_config.h build/maps/%/apq_rom.c: maps/%.map build/bin/apq_romgen build/maps/%/rom.params
	build/bin/apq_romgen --map $< --out build/maps/$* $(APQ_ROM_ARGS)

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

build/maps/%/obj/robot_main.o: firmware/host/robot_main.c $(wildcard firmware/*.h firmware/host/*.h) build/maps/%/apq_map_config.h build/.cflags build/lcmtypes/.stamp
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC) -Ibuild/maps/$* $(LCM_CFLAGS) -c $< -o $@

# The core is checked, not reviewed: no heap and no floating point helpers.
build/maps/%/libapq_core.a: build/maps/%/obj/apq.o build/maps/%/obj/apq_link.o build/maps/%/obj/apq_rom.o build/obj/firmware/rng.o
	@bad=$$(nm -u $^ | grep -E '\b(malloc|calloc|realloc|free|__(add|sub|mul|div)[sdt]f3|__float[a-z]*|__fix[a-z]*)\b' || true); \
	  if [ -n "$$bad" ]; then echo "error: firmware core uses the heap or floating point: $$bad" >&2; exit 1; fi
	@rm -f $@ && ar rcs $@ $^

ROBOT_HOST_OBJ := build/obj/host/proc_util.o build/obj/host/proc_fault.o build/obj/host/proc_lcm.o build/obj/host/proc_params.o
build/maps/%/obj/robot_store.o: firmware/host/robot_store.c firmware/host/robot_store.h $(wildcard firmware/*.h) build/maps/%/apq_map_config.h build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC) -Ibuild/maps/$* -c $< -o $@

build/maps/%/apq_robot: build/maps/%/obj/robot_main.o build/maps/%/obj/robot_store.o build/maps/%/libapq_core.a $(ROBOT_HOST_OBJ) $(LCM_C_OBJ)
	$(CC) $(CFLAGS) $^ $(LCM_LIBS) -lm -o $@

# Simulator-side code that touches the agents (apq_agent_t's size is the
# map's) is compiled per map: the two-agent driver and the batch runner.
SIM_AGENT := sim_drive batch_main batch_opts batch_out
define SIM_AGENT_RULE
build/maps/%/obj/$(1).o: sim/$(1).c $$(wildcard firmware/*.h sim/*.h firmware/host/*.h) build/maps/%/apq_map_config.h build/.cflags
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $$(INC) -Ibuild/maps/$$* -c $$< -o $$@
endef
$(foreach s,$(SIM_AGENT),$(eval $(call SIM_AGENT_RULE,$(s))))

# The in-process batch runner: the same cores, no LCM, for fast sweeps.
build/maps/%/apq_batch: $(foreach s,$(SIM_AGENT),build/maps/%/obj/$(s).o) build/obj/sim/batch_pool.o build/maps/%/libapq_core.a build/obj/host/proc_util.o $(SIM_CORE_OBJ)
	$(CC) $(CFLAGS) $^ $(CCD_LIBS) -lm -o $@

ROBOTS := $(patsubst %,build/maps/%/apq_robot,$(MAPS)) $(patsubst %,build/maps/%/apq_batch,$(MAPS))

build: deps build/apq_params.json build/bin/apq_sim build/bin/apq_romgen build/bin/apq_joint $(ROBOTS) ## build the simulator, the ROM generator and a robot per map

# ---- running ---------------------------------------------------------------
RUN_ARGS = $(APQ_RUN_ARGS)

sim-run: build ## run the 5x5 experiment (informed and uninformed) over LCM; results in runs/latest/
	PYTHONPATH=host_tools $(PY) -m apq_tools sim-run $(RUN_ARGS)

bench: build ## measure joint steps per second (batch runner, LCM processes, the lockstep comparison)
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
include host_tools/paper.mk
include host_tools/live.mk
include bench/bench.mk
