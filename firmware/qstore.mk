# firmware/qstore.mk - the sparse Q store (QSTORE=sparse): its options, its
# host variants and their targets, the unit test of the store. Included by
# the top-level Makefile before firmware/arm/arm.mk, which builds the ARM
# variants and points firmware-arm, size, vectors and test-firmware-arm at
# the store QSTORE names. firmware/README.md ("The sparse Q store") explains
# the store.
#
#   QSTORE=dense|sparse   which store firmware-arm, size, vectors and
#                         test-firmware-arm build and check, and the store of
#                         the robots of make robot, qemu-robot and sim-run
#                         (default dense)
#   APQ_SLOTS=N           sparse capacity, a power of two; default per map
#                         (apq.h: 512, fewer for maps with fewer joint states)
#
#   build/maps-sparse[-q16][-s<N>]/<map>/   host variant: libapq_core.a, apq_batch, apq_robot
#   build/arm-sparse[-q16][-s<N>]/<map>/    ARM variant (arm.mk): libapq_core.a, images, fit-*.txt
#   build/arm-host/sparse-q<B>/             vector generator and runner (23x23), stack objects (arm.mk)
# (-s<N>: built with APQ_SLOTS=N instead of the map's default.)
#
# Nothing here is part of `make build`: the sparse tests and `make paper`
# build the variants they run (make build-sparse-tests, make <binary>).

QSTORE ?= dense
ifeq ($(filter $(QSTORE),dense sparse),)
$(error QSTORE must be dense or sparse, not '$(QSTORE)')
endif
ifneq ($(APQ_SLOTS),)
ifneq ($(shell n='$(APQ_SLOTS)'; [ "$$n" -ge 2 ] 2>/dev/null && [ "$$n" -le 65536 ] && [ $$(( n & (n - 1) )) -eq 0 ] && echo ok),ok)
$(error APQ_SLOTS must be a power of two from 2 to 65536, not '$(APQ_SLOTS)')
endif
endif

# $(call SPARSE_DEFS,QBITS,SLOTS): a sparse variant's DEFINES (SLOTS '': the map's default).
SPARSE_DEFS = -DAPQ_QSTORE_SPARSE=1 -DAPQ_Q_BITS=$(1) $(if $(2),-DAPQ_SLOTS=$(2))
# $(call SPARSE_SFX,QBITS,SLOTS): the directory suffix, e.g. -q16-s1024.
SPARSE_SFX = $(if $(filter 16,$(1)),-q16)$(if $(2),-s$(2))
# The maps of the sparse all-maps targets: every map in maps/, those over
# HOST_RAM_BUDGET too (the budget is the dense agent's).
SPARSE_MAPS := $(MAPS_IN_DIR)
# The capacities variants exist for: the map's default ('' here, as _),
# the tests' 1024 (all 625 joint states of 5x5) and 16 (overflow), and
# APQ_SLOTS if given. ARM: the default and APQ_SLOTS.
SPARSE_HOST_SLOTS := _ $(sort 1024 16 $(APQ_SLOTS))
SPARSE_ARM_SLOTS  := _ $(APQ_SLOTS)
SPARSE_SFX_ = $(call SPARSE_SFX,$(1),$(filter-out _,$(2)))
SPARSE_DEFS_ = $(call SPARSE_DEFS,$(1),$(filter-out _,$(2)))

# ---- host variants ------------------------------------------------------------------
# build/maps-sparse[-q16][-s<N>]/<map>: the robot and the batch runner with the sparse store.
$(foreach q,32 16,$(foreach n,$(SPARSE_HOST_SLOTS),\
  $(call VARIANTS_PER_MAP,build/maps-sparse$(call SPARSE_SFX_,$(q),$(n)),host,$(call SPARSE_DEFS_,$(q),$(n)),apq_batch apq_robot)))

# sim-run: every robot of the run has QSTORE's store (host robots from
# build/maps-sparse/<map>/, which make robot builds; QEMU robots, arm-sparse/).
RUN_ARGS += --store $(QSTORE)

.PHONY: build-sparse build-sparse-tests

SPARSE_HOST_DIR = build/maps-sparse$(call SPARSE_SFX,$(QBITS),$(APQ_SLOTS))
build-sparse: deps $(foreach m,$(SPARSE_MAPS),$(SPARSE_HOST_DIR)/$(m)/apq_batch $(SPARSE_HOST_DIR)/$(m)/apq_robot) ## sparse-store robots and batch runners of every map: build/maps-sparse[-q16][-s<N>]/<map>/ (QBITS, APQ_SLOTS)
	@true

# What the tests of the sparse store run, besides `make build`
# (tests/integration/test_qstore.py builds them first).
SPARSE_TEST_BINS := $(foreach b,apq_batch apq_robot,build/maps-sparse-s1024/5x5/$(b) build/maps-sparse-s16/5x5/$(b) \
    build/maps-sparse/5x5/$(b) build/maps-sparse/23x23/$(b)) \
  build/maps-sparse-q16-s1024/5x5/apq_batch build/maps-sparse-q16/23x23/apq_batch \
  build/maps-q16/5x5/apq_batch build/maps-q16/23x23/apq_batch
build-sparse-tests: build $(SPARSE_TEST_BINS)
	@true

# ---- the unit test of the store (5x5, 16 slots: overflow is reachable) -----------------
SPARSE_UNIT_DIR := build/maps-sparse-s16/5x5
build/tests/test_qstore: tests/unit/sparse/test_qstore.c $(SPARSE_UNIT_DIR)/libapq_core.a build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -Wno-unused-parameter $(call SPARSE_DEFS,32,16) $(INC_ALL) -Ibuild/maps/5x5 $(DEPFLAGS) $< \
	  $(SPARSE_UNIT_DIR)/libapq_core.a -lcmocka -lm -o $@
UNIT_BINS += build/tests/test_qstore
test-unit: build/tests/test_qstore
