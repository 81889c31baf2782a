# Makefile - builds, runs and tests the APQ robots and the grid simulator.
# `make help` lists the targets and the options. Everything generated goes to
# build/ (never committed), laid out as:
#
#   build/bin/                  apq_sim (the simulator), apq_romgen (the ROM generator)
#   build/obj/                  their objects (sim/ sim-main/ proc/ host/ tools/ lcmtypes/) and firmware/rng.o,
#                               the RNG object every host core shares
#   build/lcmtypes/             lcm-gen output: c/ (compiled into the processes) and python/
#   build/maps/<map>/           one robot build per map: its ROM (rom.params, apq_map_config.h,
#                               apq_rom.c), obj/, libapq_core.a, apq_robot, apq_batch
#   build/maps-q16/<map>/       the same core with 16-bit Q values: libapq_core.a, apq_batch
#   build/paper/rom/<tag>/<map>/  a ROM for another gamma and success (tag g<G>-s<P>): its core
#                               and apq_batch, built on demand by make paper (runs in build/paper/runs/)
#   build/arm/<map>/            the Cortex-M4 core, 32-bit Q: libapq_core.a, images, fit-*.txt
#   build/arm-q16/<map>/        the same, 16-bit Q
#   build/arm-host/q<B>/        host vector tools; <map>/su/: the host core with stack-usage data
#   build/movingai/             make movingai-maps: maps/movingai/ imported with K = 2, 3, 4 robots (<map>-k<K>.map)
#   build/tests/                CMocka binaries, fuzz regression runners (objects in obj/fuzz/)
#   build/fuzz/                 libFuzzer binaries (objects in obj/) and their corpora
#
# Each of the core's variants (maps, maps-q16, paper/rom, arm, arm-q16) is one
# call of the VARIANT macro (section "build variants"). Every object has its
# dependency file next to it (x.o and x.d, from -MMD -MP), so editing a header
# rebuilds exactly the objects that include it.

.DEFAULT_GOAL := all
SHELL := /bin/bash

# ---- run options (also accepted by `make sim-run`) -------------------------
# MAP, INIT, TRIALS, SEED, ALPHA0, ..., GAMMA, SUCCESS, REWARD_STEP (the last
# three built into each map's ROM: a change rebuilds the robot), PORT: their
# defaults come from the parameter table (proc/proc_params.c), as
# `VAR ?= value` lines in build/apq_params.mk; `make help` lists them. GNU
# make remakes an included makefile first and restarts, so they are set
# before any rule needs them; make clean needs none.
ifneq ($(if $(MAKECMDGOALS),$(filter-out clean distclean,$(MAKECMDGOALS)),all),)
-include build/apq_params.mk
endif
# A map whose robot's dense agent (APQ_AGENT_BYTES in firmware/apq_types.h)
# needs more host RAM than this is not built: bytes, or with K, M, G (KiB...).
# A run holds two agents (the batch runner, or sim-run's two robots on one
# host), so 512 MiB each keeps a run within 1 GiB; 63x63's dense agent
# (1.05 GB) is over it and only its sparse variants are built (firmware/qstore.mk).
HOST_RAM_BUDGET ?= 512M

# ---- toolchain -------------------------------------------------------------
CC       ?= cc
VENV     := .venv
PY       := $(VENV)/bin/python
WARN     := -Wall -Wextra -Werror -Wshadow -Wpointer-arith -Wstrict-prototypes
CFLAGS   := -std=c11 -O2 -g $(WARN) $(EXTRA_CFLAGS)
# Every compile writes x.d next to x.o: the headers x.o was made from.
DEPFLAGS := -MMD -MP
# SANITIZE=1: everything built with AddressSanitizer and UBSan (make test SANITIZE=1).
SAN_FLAGS := -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
ifeq ($(SANITIZE),1)
CFLAGS   += $(SAN_FLAGS)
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
# $(call apt_install,PACKAGES): apt-get install, one at a time: make -j runs
# several install rules at once (the ARM toolchain and QEMU), and two
# apt-gets at once fail on dpkg's lock; flock queues ours, and the lock
# timeout waits for anyone else's.
APT_LOCK    := /var/lock/apq-apt.lock
apt_install = flock $(APT_LOCK) apt-get update -qq && \
  flock $(APT_LOCK) env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq -o DPkg::Lock::Timeout=600 $(1) >/dev/null

LCM_TYPES  := $(basename $(notdir $(wildcard lcmtypes/*.lcm)))
LCM_C_SRC  := $(patsubst %,build/lcmtypes/c/%.c,$(LCM_TYPES))
LCM_C_HDR  := $(patsubst %,build/lcmtypes/c/%.h,$(LCM_TYPES))
LCM_C_OBJ  := $(patsubst %,build/obj/lcmtypes/%.o,$(LCM_TYPES))

# LCM comes from the pinned PyPI wheel in .venv; build/lcm.mk records where.
ifneq ($(if $(MAKECMDGOALS),$(filter-out help clean distclean,$(MAKECMDGOALS)),all),)
-include build/lcm.mk
endif

LCM_CFLAGS = -I$(LCM_SITE)/include -Ibuild/lcmtypes/c
LCM_LIBS   = -L$(LCM_SITE)/lib -Wl,-rpath,$(abspath $(LCM_SITE))/lib -llcm

.PHONY: all help deps apt-deps build world-lib robot map-notes bench sim-run docs test test-unit test-integration test-python \
  clean distclean FORCE

HELP_FILES = $(filter-out build/% %.d,$(MAKEFILE_LIST))
help: ## list the targets and the main options
	@echo "make targets:"
	@grep -hE '^[a-z][a-zA-Z0-9_-]*:.*## ' $(HELP_FILES) | sed -E 's/^([^:]+):.*## (.*)/\1\t\2/' | \
	  awk -F'\t' '{printf "  %-22s %s\n", $$1, $$2}'
	@echo "options (make VAR=value), defaults from the parameter table (proc/proc_params.c);"
	@echo "MAP is a name in maps/ or the path of a .map file:"
	@printf '  %-28s %s\n' $(foreach v,$(APQ_PARAM_VARS),'$(v)=$($(v))' '$(APQ_HELP.$(v))')
	@echo "  build: HOST_RAM_BUDGET=$(HOST_RAM_BUDGET) QBITS=$(QBITS) QSTORE=$(QSTORE) APQ_SLOTS=$(or $(APQ_SLOTS),per-map)" \
	  "SANITIZE=$(or $(SANITIZE),0)" \
	  "PAPER_JOBS=$(PAPER_JOBS) FUZZ_SECONDS=$(FUZZ_SECONDS)"
	@echo "  sim-run: ROBOT0=$(ROBOT0) ROBOT1=$(ROBOT1) ROBOT2=$(ROBOT2) ROBOT3=$(ROBOT3) (robot k of the map:" \
	  "host|qemu, the Cortex-M4 image under QEMU|'cmd:PROGRAM ARGS', a program of yours)" \
	  "ROBOT_TIMEOUT=$(or $(ROBOT_TIMEOUT),5|30-with-qemu) (s a robot may be silent)" \
	  "STOCHASTIC=$(STOCHASTIC) (1: the stochastic verdict too)"

all: build ## build everything (simulator, one robot per map, tests)

# Stamps: $(call stamp,FILE,TEXT) writes TEXT into FILE while make reads the
# makefiles, and only if it differs, so FILE's date is when TEXT last changed.
# As a prerequisite it rebuilds what was made from an older TEXT. Being no
# FORCE target, it keeps make -n exact; under make -n a changed TEXT is not
# written but FILE's own rule (which writes it) is forced instead.
NO_BUILD := $(filter help clean distclean,$(MAKECMDGOALS))
DRY_RUN  := $(findstring n,$(firstword -$(MAKEFLAGS)))
stamp_differs = $(shell echo '$(2)' | cmp -s - $(1) || echo yes)
stamp = $(if $(NO_BUILD),,$(if $(DRY_RUN),$(if $(call stamp_differs,$(1),$(2)),$(eval $(1): FORCE)),\
  $(shell mkdir -p $(dir $(1)) && { echo '$(2)' | cmp -s - $(1) || echo '$(2)' > $(1); })))

# Every object depends on the compiler flags: this stamp changes only when
# they do (SANITIZE=1 on or off), and then everything is rebuilt. DEPFLAGS is
# in it so that a build/ from before the dependency files is rebuilt once:
# an object without its .d would not know its headers.
$(call stamp,build/.cflags,$(CC) $(CFLAGS) $(CORE_FLAGS) $(DEPFLAGS))
build/.cflags:
	@mkdir -p $(@D) && echo '$(CC) $(CFLAGS) $(CORE_FLAGS) $(DEPFLAGS)' > $@

# ---- dependencies ------------------------------------------------------------
deps: build/lcm.mk ## install what is missing: Debian packages (apt-get) and .venv
	@true

apt-deps: ## install the missing Debian packages the host build needs (as root)
	@missing=$$(for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:" $$missing; \
	  if [ "$$(id -u)" != 0 ]; then echo "error: need root (or sudo) for apt-get install $$missing" >&2; exit 1; fi; \
	  $(call apt_install,$$missing); \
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

# ---- maps ----------------------------------------------------------------------
# A map is known by its name, the file name without .map, and its robot is
# built into build/maps/<name>/. The build knows the maps in maps/, and MAP
# when that is the path of a map file elsewhere (make sim-run MAP=dir/any.map).
# A name is made of A-Z a-z 0-9 _ . - (it names directories and targets); a
# file in maps/ with another name is skipped with a note (make map-notes).
MAP_NAME_RE := [A-Za-z0-9_.-]+
MAPS_IN_DIR := $(sort $(patsubst %.map,%,$(shell ls -1 maps 2>/dev/null | LC_ALL=C grep -xE '$(MAP_NAME_RE)\.map')))
$(foreach m,$(MAPS_IN_DIR),$(eval map_file.$(m) := maps/$(m).map))

# MAP is a path when it has a / or ends in .map, else a name in maps/. Two
# files cannot share a name: one in maps/ owns it, and a map elsewhere with
# that name is refused. (Another file elsewhere of the same name as one used
# before replaces it in build/maps/<name>/, with a note: see ROM.)
ifneq ($(findstring /,$(MAP))$(filter %.map,$(MAP)),)
MAP_NAME := $(basename $(notdir $(MAP)))
ifneq ($(words $(MAP)),1)
$(error MAP='$(MAP)': the path of a map file may not contain spaces)
endif
ifeq ($(wildcard $(MAP)),)
$(error MAP=$(MAP): no such map file)
endif
ifeq ($(shell echo '$(MAP_NAME)' | LC_ALL=C grep -xE '$(MAP_NAME_RE)'),)
$(error MAP=$(MAP): a map's file name may use only A-Z a-z 0-9 _ . - (it names build/maps/<name>/))
endif
ifneq ($(filter $(MAP_NAME),$(MAPS_IN_DIR)),)
ifneq ($(realpath $(MAP)),$(realpath maps/$(MAP_NAME).map))
$(error MAP=$(MAP): maps/$(MAP_NAME).map has the same name and owns build/maps/$(MAP_NAME)/; rename your map file)
endif
else
map_file.$(MAP_NAME) := $(MAP)
MAP_EXTRA := $(MAP_NAME)
endif
else
MAP_NAME := $(MAP)
endif
# The maps of 3 and 4 robots in maps/multi/ (and the two-robot maps of
# make paper's families there, gridmaps.SWAP_FAMILIES) are known by name too, so that
# make sim-run MAP=swap4_16x16 and their variants' targets work, but no
# all-maps target builds them (a name in maps/ wins).
MAPS_MULTI := $(filter-out $(MAPS_IN_DIR) $(MAP_EXTRA),$(sort $(patsubst %.map,%,$(shell ls -1 maps/multi 2>/dev/null | LC_ALL=C grep -xE '$(MAP_NAME_RE)\.map'))))
$(foreach m,$(MAPS_MULTI),$(eval map_file.$(m) := maps/multi/$(m).map))
ALL_MAPS := $(MAPS_IN_DIR) $(MAP_EXTRA) $(MAPS_MULTI)

# Each map's dense agent, APQ_AGENT_BYTES(cells^2, 4) of firmware/apq_types.h
# (a map of 3 or 4 robots: the N-robot learner's value store, apq_romgen --info's),
# read from the map files without building anything (grid rows: the lines
# that are neither empty nor start with ';'). apq_romgen --max-agent-bytes
# refuses a map over the budget with the same numbers; test_any_map.py checks
# that they agree with apq_romgen --info.
MAP_BYTES := $(if $(ALL_MAPS),$(shell awk -v budget='$(HOST_RAM_BUDGET)' ' \
  FNR == 1 { f = FILENAME; rows[f] = 0 } { sub(/\r$$/, "") } $$0 == "" || /^;/ { next } \
  { if (!rows[f]++) width[f] = length($$0); if (robots[f] < 3 && /C/) robots[f] = 3; if (/D/) robots[f] = 4 } \
  END { b = budget; if (b ~ /K$$/) b *= 1024; if (b ~ /M$$/) b *= 1048576; if (b ~ /G$$/) b *= 1073741824; \
        for (f in rows) { c = rows[f] * width[f]; n = robots[f] > 2 ? 2048 * (robots[f] > 3 ? 17 : 13) + 4096 * 8 + 128 : c * c * 67 + 128; \
          printf "%s:%.0f:%s\n", f, n, (n > b + 0 ? "over" : "fits") } }' \
  $(foreach m,$(ALL_MAPS),$(map_file.$(m)))))
map_bytes = $(word 2,$(subst :, ,$(filter $(map_file.$(1)):%,$(MAP_BYTES))))
MAPS_OVER_BUDGET := $(foreach m,$(ALL_MAPS),$(if $(filter $(map_file.$(m)):%:over,$(MAP_BYTES)),$(m)))
# The maps every "all maps" target builds (build, size, firmware-arm, ...).
MAPS := $(filter-out $(MAPS_OVER_BUDGET),$(MAPS_IN_DIR))

# Asked for by name, a map over the budget is refused before anything runs.
ifneq ($(filter sim-run robot,$(MAKECMDGOALS)),)
ifeq ($(map_file.$(MAP_NAME)),)
$(error MAP=$(MAP): no maps/$(MAP).map; give a map in maps/ or the path of a .map file)
endif
ifneq ($(filter $(MAP_NAME),$(MAPS_OVER_BUDGET)),)
ifneq ($(QSTORE),sparse)
$(error MAP=$(MAP): the robot's dense agent of this map needs $(call map_bytes,$(MAP_NAME)) bytes, \
  over HOST_RAM_BUDGET=$(HOST_RAM_BUDGET) (make HOST_RAM_BUDGET=... to allow more, or QSTORE=sparse for the sparse robots))
endif
endif
endif

map-notes: ## say which files in maps/ the all-maps targets skip, and why
	@$(foreach m,$(filter $(MAPS_OVER_BUDGET),$(MAPS_IN_DIR)),echo "note: skipping maps/$(m).map: its robot's dense agent" \
	  "needs $(call map_bytes,$(m)) bytes, over HOST_RAM_BUDGET=$(HOST_RAM_BUDGET)";)
	@ls -1 maps 2>/dev/null | grep '\.map$$' | LC_ALL=C grep -vxE '$(MAP_NAME_RE)\.map' | \
	  while read -r f; do echo "note: skipping maps/$$f: a map's file name may use only A-Z a-z 0-9 _ . -"; done; true

# ---- the parameter table ---------------------------------------------------
# build/bin/apq_params writes the table as build/apq_params.mk (included
# above) and build/apq_params.json (the Python tools). It needs only a C
# compiler, so the Makefile can remake it before it knows anything else.
# Each output compiles the tool itself (a second): after `make clean build`
# the json is made after the clean, from a tool make already saw up to date.
PARAMS_SRC := proc/params_main.c proc/proc_params.c proc/proc_util.c
PARAMS_DEPS := $(PARAMS_SRC) $(wildcard proc/*.h sim/*.h firmware/*.h)
PARAMS_TOOL = mkdir -p build/bin && $(CC) $(CFLAGS) $(LAYER_INC_proc) $(PARAMS_SRC) -lm -o build/bin/apq_params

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
	@touch $@ && touch -r $@ $(LCM_C_SRC) $(LCM_C_HDR)

# Made by the stamp's recipe, with the stamp's date (so never out of date after it).
$(LCM_C_SRC) $(LCM_C_HDR): build/lcmtypes/.stamp ;

build/obj/lcmtypes/%.o: build/lcmtypes/c/%.c build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -Wno-unused-parameter $(LCM_CFLAGS) $(DEPFLAGS) -c $< -o $@

# ---- map-independent objects -----------------------------------------------
SIM_CORE := sim_map sim_collide sim_world sim_joint sim_mapf sim_run sim_json sim_summary heur sim_game sim_policy sim_verdict
SIM_CORE_OBJ := $(patsubst %,build/obj/sim/%.o,$(SIM_CORE))
# The simulator's lockstep over any transport: the protocol (sim_link) and
# the loop (sim_session) and its re-send timer (sim_rto), for apq_sim and the unit tests.
SIM_LOCKSTEP_OBJ := build/obj/sim/sim_link.o build/obj/sim/sim_session.o build/obj/sim/sim_rto.o

# ---- layers --------------------------------------------------------------------
# Each folder is compiled with the include paths of its own layer and those
# below it, so an include that reaches up does not build
# (tests/python/test_layers.py states the same rule and names the include):
#   firmware/       the robot core (-Ifirmware and the map's build directory)
#   firmware/arm/   the Cortex-M4 port and images          (firmware/arm/arm.mk)
#   sim/            the world core                          over firmware/
#   proc/           the option table, process helpers       over sim/
#   sim/main/       apq_sim, apq_batch, apq_joint           over proc/
#   firmware/host/  apq_robot, apq_bridge and the LCM port  over proc/
#   tools/          apq_romgen, apq_vecgen (build time)     over proc/
# Tests, fuzzers and bench programs see every layer (INC_ALL).
LAYER_INC_sim   := -Ifirmware -Isim
LAYER_INC_proc  := $(LAYER_INC_sim) -Iproc
LAYER_INC_main  := $(LAYER_INC_proc) -Isim/main
LAYER_INC_host  := $(LAYER_INC_proc) -Ifirmware/host
LAYER_INC_tools := $(LAYER_INC_proc) -Itools
INC_ALL := $(LAYER_INC_proc) -Isim/main -Ifirmware/host -Itools

build/obj/sim/%.o: sim/%.c build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(LAYER_INC_sim) $(CCD_CFLAGS) $(DEPFLAGS) -c $< -o $@

# The simulator's mains (apq_sim speaks LCM).
build/obj/sim-main/%.o: sim/main/%.c build/.cflags | build/lcmtypes/.stamp
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(LAYER_INC_main) $(LCM_CFLAGS) $(DEPFLAGS) -c $< -o $@

build/obj/proc/%.o: proc/%.c build/.cflags | build/lcmtypes/.stamp
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(LAYER_INC_proc) $(LCM_CFLAGS) $(DEPFLAGS) -c $< -o $@

build/obj/firmware/rng.o: firmware/rng.c build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(CORE_FLAGS) $(DEPFLAGS) -c $< -o $@

# Message signing (firmware/apq_sig.h): BLAKE2s and the trailer, map-independent,
# firmware code (no heap, no float) that every process of a keyed run links.
SIG_OBJ := build/obj/firmware/apq_blake2s.o build/obj/firmware/apq_sig.o
$(SIG_OBJ): build/obj/firmware/%.o: firmware/%.c build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(CORE_FLAGS) -Ifirmware $(DEPFLAGS) -c $< -o $@

build/obj/host/%.o: firmware/host/%.c build/.cflags | build/lcmtypes/.stamp
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(LAYER_INC_host) $(LCM_CFLAGS) $(DEPFLAGS) -c $< -o $@

build/obj/tools/%.o: tools/%.c build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(LAYER_INC_tools) $(DEPFLAGS) -c $< -o $@

# ---- the world as a shared library --------------------------------------------
# build/lib/libapq_world.so: the world core (sim_env.h over sim_world, the map
# parser, libccd's collisions, the RNG) for the Python environment
# host_tools/apq_tools/env.py (ctypes). Its own -fPIC objects in
# build/obj/pic/, so nothing the batch runner links changes; never with
# SANITIZE's flags, since a Python process cannot load an ASan library.
WORLD_LIB_CFLAGS := -std=c11 -O2 -g $(WARN) $(EXTRA_CFLAGS) -fPIC
WORLD_LIB_OBJ := $(patsubst %,build/obj/pic/sim/%.o,sim_env sim_world sim_map sim_collide) build/obj/pic/firmware/rng.o

build/obj/pic/sim/%.o: sim/%.c build/.cflags
	@mkdir -p $(@D)
	$(CC) $(WORLD_LIB_CFLAGS) $(LAYER_INC_sim) $(CCD_CFLAGS) $(DEPFLAGS) -c $< -o $@

build/obj/pic/firmware/rng.o: firmware/rng.c build/.cflags
	@mkdir -p $(@D)
	$(CC) $(WORLD_LIB_CFLAGS) $(CORE_FLAGS) $(DEPFLAGS) -c $< -o $@

build/lib/libapq_world.so: $(WORLD_LIB_OBJ)
	@mkdir -p $(@D)
	$(CC) $(WORLD_LIB_CFLAGS) -shared -Wl,-z,defs $^ $(CCD_LIBS) -lm -o $@

world-lib: build/lib/libapq_world.so ## build the world's shared library for the Python environment (apq_tools.env)

# The ROM generator needs the map and the world model, and the joint search
# only to refuse a map without a joint plan (the ROM holds no optimum), not
# the run loop.
build/bin/apq_romgen: build/obj/tools/apq_romgen.o build/obj/sim/sim_map.o \
    build/obj/sim/sim_collide.o build/obj/sim/sim_world.o build/obj/sim/sim_joint.o build/obj/sim/sim_mapf.o build/obj/sim/heur.o build/obj/firmware/rng.o \
    build/obj/proc/proc_params.o build/obj/proc/proc_util.o
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $^ $(CCD_LIBS) -lm -o $@

build/bin/apq_sim: build/obj/sim-main/sim_main.o $(SIM_LOCKSTEP_OBJ) build/obj/proc/proc_params.o build/obj/proc/proc_util.o \
    build/obj/proc/proc_fault.o build/obj/proc/proc_lcm.o build/obj/proc/proc_key.o $(SIM_CORE_OBJ) build/obj/firmware/rng.o \
    $(SIG_OBJ) $(LCM_C_OBJ)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $^ $(CCD_LIBS) $(LCM_LIBS) -lm -o $@

# The joint optimum of a map (sim_joint.h) and its timing, for make bench.
build/bin/apq_joint: build/obj/sim-main/joint_main.o build/obj/proc/proc_params.o build/obj/proc/proc_util.o $(SIM_CORE_OBJ) build/obj/firmware/rng.o
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $^ $(CCD_LIBS) -lm -o $@

# What every robot process links (apq_robot, apq_bridge): the LCM half of a robot and the process helpers.
ROBOT_HOST_OBJ := build/obj/host/robot_lcm.o build/obj/proc/proc_util.o build/obj/proc/proc_fault.o build/obj/proc/proc_lcm.o \
  build/obj/proc/proc_params.o build/obj/proc/proc_key.o $(SIG_OBJ)

# ---- a map's ROM -----------------------------------------------------------------
# $(call ROM,DIR,MAP,GAMMA,SUCCESS,REWARD_STEP[,ANY_SIZE]): DIR/apq_map_config.h and
# DIR/apq_rom.c, written by apq_romgen for map MAP (a name of ALL_MAPS).
# DIR/rom.params, a stamp, records the inputs, so a new GAMMA, or another file
# of the same name (MAP=elsewhere/name.map, with a note), rebuilds just this
# ROM; so does a new apq_romgen. apq_romgen refuses a map over
# HOST_RAM_BUDGET (exit 2) before anything of it is compiled, unless ANY_SIZE
# is given: the ROM of build/maps/<map> of a map over the budget, which only
# the sparse variants use (firmware/qstore.mk; the dense ones are refused below).
rom_params = map=$(abspath $(map_file.$(2))) gamma=$(3) success=$(4) reward_step=$(5)
# $(call rom_stamp,DIR,MAPFILE,TEXT): the stamp DIR/rom.params, with a note
# when the map file is another one than the one DIR was built from.
rom_stamp = $(if $(NO_BUILD)$(DRY_RUN),$(call stamp,$(1)/rom.params,$(3)),$(shell mkdir -p $(1) && \
  new='$(3)'; if ! echo "$$new" | cmp -s - $(1)/rom.params; then \
    old=$$(sed -n 's/^map=\([^ ]*\) .*/\1/p' $(1)/rom.params 2>/dev/null); \
    if [ -n "$$old" ] && [ "$$old" != '$(abspath $(2))' ]; then \
      echo "note: $(1)/ was built from $$old; rebuilding it from $(2)" >&2; fi; \
    echo "$$new" > $(1)/rom.params; fi))

define ROM
$(call rom_stamp,$(1),$(map_file.$(2)),$(rom_params))
$(1)/rom.params:
	@mkdir -p $$(@D) && echo '$(rom_params)' > $$@

$(1)/apq_map_config.h: $(map_file.$(2)) build/bin/apq_romgen $(1)/rom.params
	build/bin/apq_romgen --map $(map_file.$(2)) --out $(1) --gamma $(3) --success $(4) --reward-step $(5) \
	  $(if $(6),,--max-agent-bytes $(HOST_RAM_BUDGET))

# Written by the same command, after the header (so never older than it).
$(1)/apq_rom.c: $(1)/apq_map_config.h ;
endef

# ---- build variants -------------------------------------------------------------
# A variant is the firmware core compiled one way for one map, in a directory
# of its own, and the programs linked with it:
#
#   $(eval $(call VARIANT,DIR,ROMDIR,TOOLCHAIN,DEFINES,PROGRAMS))
#
#   DIR        the build directory: DIR/obj/*.o, DIR/libapq_core.a, the programs
#   ROMDIR     the directory of the map's apq_map_config.h and apq_rom.c
#              (build/maps/<map> unless the variant has a ROM of its own: $(call ROM,...))
#   TOOLCHAIN  host or arm: the *_host and *_arm variables below
#   DEFINES    -D flags of every object of the variant, e.g. -DAPQ_Q_BITS=16
#   PROGRAMS   what to link, each a macro LINK_<program>(DIR,ROMDIR,DEFINES):
#              host: apq_batch apq_robot; arm (arm.mk): arm_images arm_vectors,
#              arm_uart (qemu.mk: the serial robot image)
#
# It defines DIR/obj/{apq,apq_link,apq_rom}.o, DIR/libapq_core.a with the
# RNG after the nm check that the core uses no heap and no floating point,
# and the programs. VARIANTS_PER_MAP calls it for every map, ROM from
# build/maps/<map>. A new variant is one line and its target, e.g.
#   $(call VARIANTS_PER_MAP,build/maps-sparse,host,-DAPQ_QSTORE=APQ_QSTORE_SPARSE,apq_batch)
#   batch-sparse: $(patsubst %,build/maps-sparse/%/apq_batch,$(MAPS)) ## ...

# How each toolchain compiles the core, archives it and lists what it may not use.
CORE_CC_host = $(CC) $(CFLAGS) $(CORE_FLAGS)
AR_host      = ar
FLAGS_host   = build/.cflags
rng_host     = build/obj/firmware/rng.o
banned_host  = nm -u $(1) | grep -E '\b(malloc|calloc|realloc|free|__(add|sub|mul|div)[sdt]f3|__float[a-z]*|__fix[a-z]*)\b'
# (arm: arm.mk; no flags stamp, its flags are fixed; the RNG is compiled per variant.)

# Recipe line: fail when FILES (default: the rule's prerequisites) use the heap
# or floating-point helpers. The core is checked, not reviewed.
forbid_heap_and_float = @bad=$$($(call banned_$(1),$(or $(2),$^)) || true); \
  if [ -n "$$bad" ]; then $(if $(2),rm -f $(2);) \
    echo "error: $@: the firmware core uses the heap or floating point:" $$bad >&2; exit 1; fi

define VARIANT
$(1)/obj/%.o: firmware/%.c $$(FLAGS_$(3)) | $(2)/apq_map_config.h $$(TOOL_$(3))
	@mkdir -p $$(@D)
	$$(CORE_CC_$(3)) $(4) -Ifirmware -I$(2) $$(DEPFLAGS) -c $$< -o $$@

$(1)/obj/apq_rom.o: $(2)/apq_rom.c $$(FLAGS_$(3)) | $(2)/apq_map_config.h $$(TOOL_$(3))
	@mkdir -p $$(@D)
	$$(CORE_CC_$(3)) $(4) -Ifirmware -I$(2) $$(DEPFLAGS) -c $$< -o $$@

$(1)/libapq_core.a: $(1)/obj/apq.o $(1)/obj/apq_multi.o $(1)/obj/apq_common.o $(1)/obj/apq_link.o $(1)/obj/apq_rom.o $(call rng_$(3),$(1))
	$$(call forbid_heap_and_float,$(3))
	@rm -f $$@ && $$(AR_$(3)) rcs $$@ $$^

$(foreach p,$(5),$(call LINK_$(p),$(1),$(2),$(4)))
endef
VARIANTS_PER_MAP = $(foreach m,$(ALL_MAPS),$(eval $(call VARIANT,$(1)/$(m),build/maps/$(m),$(2),$(3),$(4))))

# ---- host programs --------------------------------------------------------------
# Simulator-side code that touches the agents (apq_agent_t's size is the
# map's) is compiled per variant: the two-agent driver and the batch runner.
SIM_AGENT := sim_drive batch_main batch_opts batch_out
SIM_AGENT_SRC_sim_drive := sim/sim_drive.c
$(foreach s,batch_main batch_opts batch_out,$(eval SIM_AGENT_SRC_$(s) := sim/main/$(s).c))
define SIM_AGENT_OBJ
$(1)/obj/$(4).o: $(SIM_AGENT_SRC_$(4)) build/.cflags | $(2)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $(3) $$(LAYER_INC_$(if $(filter sim/main/%,$(SIM_AGENT_SRC_$(4))),main,sim)) -I$(2) $$(DEPFLAGS) -c $$< -o $$@

endef

# The in-process batch runner: the same cores, no LCM, for fast sweeps.
define LINK_apq_batch
$(foreach s,$(SIM_AGENT),$(call SIM_AGENT_OBJ,$(1),$(2),$(3),$(s)))
$(1)/apq_batch: $(foreach s,$(SIM_AGENT),$(1)/obj/$(s).o) build/obj/sim-main/batch_pool.o $(1)/libapq_core.a \
    build/obj/proc/proc_params.o build/obj/proc/proc_util.o $$(SIM_CORE_OBJ)
	$$(CC) $$(CFLAGS) $$^ $$(CCD_LIBS) -lm -o $$@

endef

# The robot process: the robot loop of the ARM images (firmware/robot_fw.c,
# compiled as the core is) over the LCM port, with its checkpoint store.
# robot_lcm.o, its LCM half, is the bridge's too (ROBOT_HOST_OBJ).
define LINK_apq_robot
$(1)/obj/robot_main.o $(1)/obj/port_lcm.o: $(1)/obj/%.o: firmware/host/%.c build/.cflags | $(2)/apq_map_config.h build/lcmtypes/.stamp
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $(3) $$(LAYER_INC_host) -I$(2) $$(LCM_CFLAGS) $$(DEPFLAGS) -c $$< -o $$@

$(1)/obj/robot_store.o: firmware/host/robot_store.c build/.cflags | $(2)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $(3) $$(LAYER_INC_host) -I$(2) $$(DEPFLAGS) -c $$< -o $$@

$(1)/apq_robot: $(1)/obj/robot_main.o $(1)/obj/port_lcm.o $(1)/obj/robot_fw.o $(1)/obj/robot_store.o $(1)/libapq_core.a \
    $$(ROBOT_HOST_OBJ) $$(LCM_C_OBJ)
	$$(CC) $$(CFLAGS) $$^ $$(LCM_LIBS) -lm -o $$@

endef

# ---- the host variants (the ARM ones are in firmware/arm/arm.mk, the paper's
# ROMs in host_tools/paper.mk) ------------------------------------------------------
# build/maps/<map>: the ROM built for GAMMA, SUCCESS, REWARD_STEP; the robot and the batch runner.
$(foreach m,$(ALL_MAPS),$(eval $(call ROM,build/maps/$(m),$(m),$(GAMMA),$(SUCCESS),$(REWARD_STEP),$(filter $(m),$(MAPS_OVER_BUDGET)))))
$(call VARIANTS_PER_MAP,build/maps,host,,apq_batch apq_robot)
# build/maps-q16/<map>: 16-bit Q values (the ROM stays Q16.16; the agent rounds it when it loads it).
$(call VARIANTS_PER_MAP,build/maps-q16,host,-DAPQ_Q_BITS=16,apq_batch)
# build/maps-multi2/<map>: the N-robot learner built for a two-robot map, with
# room for every state of 5x5: it must learn what the pair learner does
# (tests/integration/test_multi.py compares the two).
MULTI2_DEFS := -DAPQ_LEARNER_MULTI=1 -DAPQ_SLOTS=1024 -DAPQ_VALUE_SLOTS=16384
$(call VARIANTS_PER_MAP,build/maps-multi2,host,$(MULTI2_DEFS),apq_batch)
$(call VARIANTS_PER_MAP,build/maps-multi2-q16,host,$(MULTI2_DEFS) -DAPQ_Q_BITS=16,apq_batch)
# The N-robot learner's unit tests (tests/unit/multi/): the core of a
# three-robot map, with the default capacities and with 4 state and 8 value
# slots (a full store).
map_file.three_5x5 := tests/maps/three_5x5.map
$(eval $(call ROM,build/tests/maps/three_5x5,three_5x5,$(GAMMA),$(SUCCESS),$(REWARD_STEP),))
$(eval $(call VARIANT,build/tests/multi/three_5x5,build/tests/maps/three_5x5,host,,))
$(eval $(call VARIANT,build/tests/multi-s4/three_5x5,build/tests/maps/three_5x5,host,-DAPQ_SLOTS=4 -DAPQ_VALUE_SLOTS=8,))
build/tests/test_multi_store: tests/unit/multi/test_multi_store.c build/tests/multi/three_5x5/libapq_core.a build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC_ALL) -Ibuild/tests/maps/three_5x5 $(DEPFLAGS) $< build/tests/multi/three_5x5/libapq_core.a \
	  -lcmocka -lm -o $@
build/tests/test_multi_full: tests/unit/multi/test_multi_full.c build/tests/multi-s4/three_5x5/libapq_core.a build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -DAPQ_SLOTS=4 -DAPQ_VALUE_SLOTS=8 $(INC_ALL) -Ibuild/tests/maps/three_5x5 $(DEPFLAGS) $< \
	  build/tests/multi-s4/three_5x5/libapq_core.a -lcmocka -lm -o $@
UNIT_BINS += build/tests/test_multi_store build/tests/test_multi_full
test-unit: build/tests/test_multi_store build/tests/test_multi_full
# build/maps-values-big/<map>: the N-robot learner with room for 65,536 states
# and 1,048,576 values (9.5 MB an agent): how much informed and uninformed
# robots learn in when nothing is skipped (the measurement behind
# apq_multi.h's default capacities; firmware/README.md, "The N-robot store";
# section 8 of docs/RESULTS.md). Built for a two-robot map too
# (APQ_LEARNER_MULTI=1), where it learns what the pair learner does.
$(call VARIANTS_PER_MAP,build/maps-values-big,host,-DAPQ_LEARNER_MULTI=1 -DAPQ_SLOTS=65536 -DAPQ_VALUE_SLOTS=1048576,apq_batch)
# (and build/maps-values-huge/<map>: 2^21 states and 2^23 values, 90 MB an agent)
$(call VARIANTS_PER_MAP,build/maps-values-huge,host,-DAPQ_SLOTS=2097152 -DAPQ_VALUE_SLOTS=8388608,apq_batch)
.PHONY: build-multi-tests
build-multi-tests: build build/maps-multi2/5x5/apq_batch build/maps-multi2-q16/5x5/apq_batch build/maps-q16/5x5/apq_batch \
    build/maps-multi2/23x23/apq_batch ## what tests/integration/test_multi.py runs besides make build
	@true
# A map over HOST_RAM_BUDGET has its ROM in build/maps/<map>/, for the sparse
# variants, but no dense host build: asked for by file name, its objects are
# refused before one is compiled.
$(foreach m,$(MAPS_OVER_BUDGET),$(foreach d,build/maps/$(m) build/maps-q16/$(m),\
  $(eval $(patsubst %,$(d)/obj/%.o,apq apq_multi apq_link apq_rom $(SIM_AGENT) robot_main port_lcm robot_fw robot_store): | over-budget.$(m))))
over-budget.%:
	@echo "error: maps/$*.map: the robot's dense agent of this map needs $(call map_bytes,$*) bytes," \
	  "over HOST_RAM_BUDGET=$(HOST_RAM_BUDGET); build its sparse variants instead (make build-sparse)" >&2; exit 2

# ---- the robot core as a shared library, per map -----------------------------
# build/maps/<map>/libapq_policy.so: the core of the map's robot (apq.c or
# apq_multi.c, apq_common.c, its ROM, the RNG) behind firmware/host/policy_lib.h, for
# the Python policy object host_tools/apq_tools/apq_policy.py (ctypes). Its
# own -fPIC objects in build/maps/<map>/pic/, so nothing the robots and the
# batch runner link changes; never with SANITIZE's flags, since a Python
# process cannot load an ASan library. The core's no-heap, no-float check
# applies to it too.
POLICY_LIB_CFLAGS := -std=c11 -O2 -g $(WARN) $(EXTRA_CFLAGS) -fPIC
POLICY_LIB_OBJ := apq apq_multi apq_common rng apq_rom policy_lib
define POLICY_LIB
build/maps/$(1)/pic/%.o: firmware/%.c build/.cflags | build/maps/$(1)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(POLICY_LIB_CFLAGS) $$(CORE_FLAGS) -Ifirmware -Ibuild/maps/$(1) $$(DEPFLAGS) -c $$< -o $$@

build/maps/$(1)/pic/apq_rom.o: build/maps/$(1)/apq_rom.c build/.cflags | build/maps/$(1)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(POLICY_LIB_CFLAGS) $$(CORE_FLAGS) -Ifirmware -Ibuild/maps/$(1) $$(DEPFLAGS) -c $$< -o $$@

build/maps/$(1)/pic/policy_lib.o: firmware/host/policy_lib.c build/.cflags | build/maps/$(1)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(POLICY_LIB_CFLAGS) $$(CORE_FLAGS) -Ifirmware -Ifirmware/host -Ibuild/maps/$(1) $$(DEPFLAGS) -c $$< -o $$@

build/maps/$(1)/libapq_policy.so: $(patsubst %,build/maps/$(1)/pic/%.o,$(POLICY_LIB_OBJ))
	$$(call forbid_heap_and_float,host)
	$$(CC) $$(POLICY_LIB_CFLAGS) -shared -Wl,-z,defs $$^ -o $$@

endef
$(foreach m,$(filter-out $(MAPS_OVER_BUDGET),$(ALL_MAPS)),$(eval $(call POLICY_LIB,$(m))))
POLICY_LIBS := $(patsubst %,build/maps/%/libapq_policy.so,$(MAPS))
.PHONY: policy-lib
policy-lib: deps build/maps/$(MAP_NAME)/libapq_policy.so ## build the robot core of MAP as a shared library for Python (build/maps/<map>/libapq_policy.so; make build builds every map's)

ROBOTS := $(patsubst %,build/maps/%/apq_robot,$(MAPS)) $(patsubst %,build/maps/%/apq_batch,$(MAPS))

build: deps map-notes build/apq_params.json build/lib/libapq_world.so build/bin/apq_sim build/bin/apq_romgen build/bin/apq_joint $(ROBOTS) ## build the simulator, the ROM generator and a robot per map in maps/

build: $(POLICY_LIBS)

# QSTORE=sparse (from the command line; firmware/qstore.mk): the sparse-store ones, which sim-run then runs.
ROBOT_DIR := build/maps$(if $(filter sparse,$(QSTORE)),-sparse)
robot: deps $(ROBOT_DIR)/$(MAP_NAME)/apq_robot $(ROBOT_DIR)/$(MAP_NAME)/apq_batch ## build the robot and batch runner of MAP only (a name in maps/ or a path; QSTORE=sparse: build/maps-sparse/<map>/)

# ---- running ---------------------------------------------------------------
RUN_ARGS = $(APQ_RUN_ARGS)
# STOCHASTIC=1: the stochastic verdict too (sim-run --stochastic, apq_sim --stochastic).
STOCHASTIC ?= 0
RUN_ARGS += $(if $(filter 1,$(STOCHASTIC)),--stochastic)

sim-run: build robot ## run the experiment on MAP (default 5x5; informed and uninformed) over LCM; results in runs/latest/ (QSTORE=sparse: sparse-store robots)
	PYTHONPATH=host_tools $(PY) -m apq_tools sim-run $(RUN_ARGS)

# docs/USAGE.md's options tables are generated from the parameter table;
# tests/python/test_docs.py fails when the committed ones are stale.
docs: deps build/apq_params.json ## rewrite the options tables of docs/USAGE.md from the parameter table (build/apq_params.json)
	PYTHONPATH=host_tools $(PY) -m apq_tools docs-options docs/USAGE.md

# The MovingAI benchmark maps (maps/movingai/<map>.map, each with its scenario
# <map>-random-1.scen) imported with the scenario's first K agents, K = 2..4:
# build/movingai/<map>-k<K>.map. Inputs only, so maps/movingai/ is no robot of
# make build; make robot MAP=build/movingai/<map>-k2.map builds one.
MOVINGAI_MAPS := $(basename $(notdir $(wildcard maps/movingai/*.map)))
MOVINGAI_K    := 2 3 4
MOVINGAI_OUT  := $(foreach m,$(MOVINGAI_MAPS),$(foreach k,$(MOVINGAI_K),build/movingai/$(m)-k$(k).map))
.PHONY: movingai-maps
movingai-maps: $(MOVINGAI_OUT) ## import the MovingAI maps of maps/movingai/ with their scenario's first K = 2, 3, 4 agents: build/movingai/<map>-k<K>.map
define MOVINGAI_RULE
build/movingai/$(1)-k$(2).map: maps/movingai/$(1).map maps/movingai/$(1)-random-1.scen host_tools/apq_tools/movingai.py | deps
	PYTHONPATH=host_tools $(PY) -m apq_tools import-movingai $$(word 1,$$^) $$(word 2,$$^) --agents $(2) -o $$@
endef
$(foreach m,$(MOVINGAI_MAPS),$(foreach k,$(MOVINGAI_K),$(eval $(call MOVINGAI_RULE,$(m),$(k)))))

bench: build ## measure joint steps per second (batch runner, LCM processes, the lockstep comparison, the PettingZoo env)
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
include firmware/qstore.mk
include firmware/arm/arm.mk
include host_tools/paper.mk
include host_tools/live.mk
include bench/bench.mk

# The headers each object was built from (see DEPFLAGS). A .d file's first
# prerequisite is its object's source; when that source has moved (a file
# changed folders), the old path would stop make ("No rule to make target"),
# so such a .d and its object are removed and the object is built anew from
# its new place.
ifeq ($(filter help clean distclean,$(MAKECMDGOALS)),)
STALE_DEPS := $(shell find build -name '*.d' -type f -exec awk 'FNR == 1 { sub(/^[^:]*: */, ""); split($$0, p, " "); \
  if (p[1] != "" && p[1] != "\\") { if ((getline line < p[1]) < 0) print FILENAME; else close(p[1]) } nextfile }' {} + 2>/dev/null)
$(foreach d,$(STALE_DEPS),$(shell rm -f $(d) $(d:.d=.o)))
-include $(filter-out $(STALE_DEPS),$(shell find build -name '*.d' -type f 2>/dev/null))
endif
