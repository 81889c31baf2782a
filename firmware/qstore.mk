# firmware/qstore.mk - the sparse Q store (QSTORE=sparse): host robots and
# batch runners, Cortex-M4 cores and images, their size report, and the
# 23x23 vector test. Included by the top-level Makefile after arm.mk.
# firmware/README.md ("The sparse Q store") explains the store.
#
#   QSTORE=dense|sparse   which store firmware-arm, size, vectors and
#                         test-firmware-arm build and check (default dense)
#   APQ_SLOTS=N           sparse capacity, a power of two; default per map
#                         (apq.h: 512, fewer for maps with fewer joint states)
#
#   build/maps-sparse[-q16][-s<N>]/<map>/   host build: libapq_core.a, apq_batch, apq_robot
#   build/arm-sparse[-q16][-s<N>]/<map>/    ARM build: libapq_core.a, apq_robot.elf, fit-*.txt
#   build/arm-host/sparse-q<B>/             vector generator and runner (23x23), stack objects
# (-s<N>: built with APQ_SLOTS=N instead of the map's default.)

QSTORE ?= dense
ifeq ($(filter $(QSTORE),dense sparse),)
$(error QSTORE must be dense or sparse, not '$(QSTORE)')
endif
ifneq ($(APQ_SLOTS),)
ifneq ($(shell n='$(APQ_SLOTS)'; [ "$$n" -ge 2 ] 2>/dev/null && [ "$$n" -le 65536 ] && [ $$(( n & (n - 1) )) -eq 0 ] && echo ok),ok)
$(error APQ_SLOTS must be a power of two from 2 to 65536, not '$(APQ_SLOTS)')
endif
endif

SPARSE_DEFS = -DAPQ_QSTORE_SPARSE=1 -DAPQ_Q_BITS=$(1) $(if $(2),-DAPQ_SLOTS=$(2))
# Directory suffix of a variant: $(1) Q bits, $(2) slots ('' = the map's default).
SPARSE_SFX = $(if $(filter 16,$(1)),-q16)$(if $(2),-s$(2))
# The slot counts rules exist for: the default, the tests' 1024 (all 625
# joint states of 5x5) and 16 (overflow), and APQ_SLOTS if given.
SPARSE_SLOT_SET := $(sort 1024 16 $(APQ_SLOTS))
SPARSE_HDRS := $(wildcard firmware/*.h)

# ---- host builds ---------------------------------------------------------------
# The batch runner is sim/batch_main.c built against the sparse core. Until
# its greedy-trajectory helper reads the agent through apq_q_value() and
# apq_history_len() (apq.h), a copy with those two reads replaced is
# compiled; the check fails the build if anything else touches the table.
define SPARSE_HOST_RULES
# $(1) map, $(2) Q bits, $(3) slots or empty; $(4) directory
$(4)/obj/%.o: firmware/%.c $(SPARSE_HDRS) build/maps/$(1)/apq_map_config.h build/.cflags
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $$(CORE_FLAGS) $(call SPARSE_DEFS,$(2),$(3)) -Ifirmware -Ibuild/maps/$(1) -c $$< -o $$@

$(4)/obj/apq_rom.o: build/maps/$(1)/apq_rom.c build/maps/$(1)/apq_map_config.h build/.cflags
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $$(CORE_FLAGS) $(call SPARSE_DEFS,$(2),$(3)) -Ifirmware -Ibuild/maps/$(1) -c $$< -o $$@

$(4)/libapq_core.a: $(4)/obj/apq.o $(4)/obj/apq_link.o $(4)/obj/apq_rom.o build/obj/firmware/rng.o
	@bad=$$$$(nm -u $$^ | grep -E '\b(malloc|calloc|realloc|free|__(add|sub|mul|div)[sdt]f3|__float[a-z]*|__fix[a-z]*)\b' || true); \
	  if [ -n "$$$$bad" ]; then echo "error: firmware core uses the heap or floating point: $$$$bad" >&2; exit 1; fi
	@rm -f $$@ && ar rcs $$@ $$^

$(4)/batch_main.c: sim/batch_main.c
	@mkdir -p $$(@D)
	@sed -e 's/apq_q_load(ag->q\[s\]\[a\]\[b\])/apq_q_value(ag, s, (unsigned)a, (unsigned)b)/' \
	     -e 's/ag->hist_len\[s\]/apq_history_len(ag, s)/' $$< > $$@.tmp
	@if grep -nE -- '->(q|hist_len|hist_bits)\[' $$@.tmp; then \
	  echo "error: sim/batch_main.c reads the dense table directly; use apq_q_value/apq_history_len" >&2; rm -f $$@.tmp; exit 1; fi
	@mv $$@.tmp $$@

$(4)/obj/batch_main.o: $(4)/batch_main.c $(SPARSE_HDRS) $(wildcard sim/*.h) build/maps/$(1)/apq_map_config.h build/.cflags
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $(call SPARSE_DEFS,$(2),$(3)) $$(INC) -Ibuild/maps/$(1) -c $$< -o $$@

$(4)/apq_batch: $(4)/obj/batch_main.o $(4)/libapq_core.a build/obj/host/proc_util.o $$(SIM_CORE_OBJ)
	$$(CC) $$(CFLAGS) $$^ $$(CCD_LIBS) -lm -o $$@

$(4)/obj/robot_main.o: firmware/host/robot_main.c $(SPARSE_HDRS) $(wildcard firmware/host/*.h) build/maps/$(1)/apq_map_config.h build/.cflags build/lcmtypes/.stamp
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $(call SPARSE_DEFS,$(2),$(3)) $$(INC) -Ibuild/maps/$(1) $$(LCM_CFLAGS) -c $$< -o $$@

$(4)/obj/robot_store.o: firmware/host/robot_store.c firmware/host/robot_store.h $(SPARSE_HDRS) build/maps/$(1)/apq_map_config.h build/.cflags
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $(call SPARSE_DEFS,$(2),$(3)) $$(INC) -Ibuild/maps/$(1) -c $$< -o $$@

$(4)/apq_robot: $(4)/obj/robot_main.o $(4)/obj/robot_store.o $(4)/libapq_core.a $$(ROBOT_HOST_OBJ) $$(LCM_C_OBJ)
	$$(CC) $$(CFLAGS) $$^ $$(LCM_LIBS) -lm -o $$@
endef
$(foreach m,$(MAPS),$(foreach q,32 16,$(foreach n,'' $(SPARSE_SLOT_SET),\
  $(eval $(call SPARSE_HOST_RULES,$(m),$(q),$(subst '',,$(n)),build/maps-sparse$(call SPARSE_SFX,$(q),$(subst '',,$(n)))/$(m))))))

SPARSE_HOST_DIR = build/maps-sparse$(call SPARSE_SFX,$(1),$(APQ_SLOTS))
SPARSE_BINS = $(foreach m,$(MAPS),$(call SPARSE_HOST_DIR,$(1))/$(m)/apq_batch $(call SPARSE_HOST_DIR,$(1))/$(m)/apq_robot)

# `make build` includes the default sparse robots and batch runners (32-bit Q).
build: $(patsubst %,build/maps-sparse/%/apq_batch,$(MAPS)) $(patsubst %,build/maps-sparse/%/apq_robot,$(MAPS))

.PHONY: build-sparse build-sparse-tests firmware-arm-sparse size-sparse vectors-sparse test-firmware-arm-sparse

build-sparse: deps $(call SPARSE_BINS,$(QBITS)) ## sparse-store robots and batch runners for every map: build/maps-sparse[-q16][-s<N>]/<map>/ (QBITS, APQ_SLOTS)
	@true

# What the tests of the sparse store use, besides `make build`.
SPARSE_TEST_BINS := $(foreach b,apq_batch apq_robot,build/maps-sparse-s1024/5x5/$(b) build/maps-sparse-s16/5x5/$(b)) \
  build/maps-sparse-q16-s1024/5x5/apq_batch build/maps-sparse-q16/23x23/apq_batch \
  build/maps-q16/5x5/apq_batch build/maps-q16/23x23/apq_batch
build-sparse-tests: build $(SPARSE_TEST_BINS)
	@true

# Objects compiled from sources that include the generated LCM headers must
# be rebuilt when the types change (robot_report_t grew the store fields); the
# Makefile orders them after the generation only (| build/lcmtypes/.stamp),
# and sim_main.o did not depend on the headers it includes. To move into the
# Makefile's rules.
build/obj/sim/sim_main.o $(patsubst %,build/maps/%/obj/robot_main.o,$(MAPS)) build/tests/fuzz_regress_msgs: build/lcmtypes/.stamp
build/obj/sim/sim_main.o: $(wildcard sim/*.h firmware/*.h firmware/host/*.h)

# ---- the unit test of the store (5x5, 16 slots: overflow is reachable) --------
SPARSE_UNIT_DIR := build/maps-sparse-s16/5x5
build/tests/test_qstore: tests/unit/sparse/test_qstore.c $(SPARSE_UNIT_DIR)/libapq_core.a build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -Wno-unused-parameter $(call SPARSE_DEFS,32,16) $(INC) -Ibuild/maps/5x5 $< \
	  $(SPARSE_UNIT_DIR)/libapq_core.a -lcmocka -lm -o $@
UNIT_BINS += build/tests/test_qstore
test-unit: build/tests/test_qstore

# ---- ARM builds (the ARM_RULES of arm.mk, with the sparse flags) ----------------
SPARSE_ARM_DIR = build/arm-sparse$(call SPARSE_SFX,$(1),$(2))
arm_size_inputs_dense := $(ARM_SIZE_INPUTS)
ARM_SIZE_INPUTS :=
$(foreach m,$(MAPS),$(foreach q,32 16,$(foreach n,'' $(SPARSE_SLOT_SET),\
  $(eval $(call ARM_RULES,$(m),$(q),$(call SPARSE_ARM_DIR,$(q),$(subst '',,$(n)))/$(m))))))
SPARSE_ARM_SIZE_INPUTS := $(ARM_SIZE_INPUTS)
ARM_SIZE_INPUTS := $(arm_size_inputs_dense)
# The flags ride on the targets (pattern-specific), the rules stay arm.mk's.
build/arm-sparse/%: ARM_CFLAGS += -DAPQ_QSTORE_SPARSE=1
build/arm-sparse-q16/%: ARM_CFLAGS += -DAPQ_QSTORE_SPARSE=1
$(foreach n,$(SPARSE_SLOT_SET),$(eval build/arm-sparse-s$(n)/%: ARM_CFLAGS += -DAPQ_QSTORE_SPARSE=1 -DAPQ_SLOTS=$(n)))
$(foreach n,$(SPARSE_SLOT_SET),$(eval build/arm-sparse-q16-s$(n)/%: ARM_CFLAGS += -DAPQ_QSTORE_SPARSE=1 -DAPQ_SLOTS=$(n)))

# ---- vectors: 23x23, host and ARM ---------------------------------------------
# tests/vectors/sparse-q<B>/23x23_{informed,uninformed}.vec: written by the
# same apq_vecgen built against the sparse 23x23 core (default slots): 3000
# steps, so that the uninformed robots fill their 512 slots and skip updates,
# with a Q checksum every 500 (a checksum covers all 279,841 joint states).
SPARSE_VEC_MAP := 23x23
SPARSE_VEC_DEFS := -DVEC_STEPS=3000 -DVEC_CHECK_EVERY=500 -DVEC_FILE_INFORMED='"$(SPARSE_VEC_MAP)_informed.vec"' \
  -DVEC_FILE_UNINFORMED='"$(SPARSE_VEC_MAP)_uninformed.vec"'
define SPARSE_VEC_RULES
# $(1) Q bits
build/arm-host/sparse-q$(1)/obj/%.o: firmware/arm/%.c $(ARM_HDRS) firmware/arm/vec_set.inc build/maps/$(SPARSE_VEC_MAP)/apq_map_config.h $(wildcard tests/vectors/sparse-q$(1)/*.vec) build/.cflags
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $(call SPARSE_DEFS,$(1),) $(SPARSE_VEC_DEFS) $$(INC) -Ifirmware/arm -Ibuild/maps/$(SPARSE_VEC_MAP) -Itests/vectors/sparse-q$(1) -c $$< -o $$@

build/arm-host/sparse-q$(1)/apq_vecgen: build/arm-host/sparse-q$(1)/obj/vecgen.o build/maps-sparse$(call SPARSE_SFX,$(1),)/$(SPARSE_VEC_MAP)/libapq_core.a $$(SIM_CORE_OBJ)
	$$(CC) $$(CFLAGS) $$^ $$(CCD_LIBS) -lm -o $$@

build/arm-host/sparse-q$(1)/apq_vecrun: build/arm-host/sparse-q$(1)/obj/vec_main_host.o build/arm-host/sparse-q$(1)/obj/vec_run.o build/arm-host/sparse-q$(1)/obj/vec_data.o build/maps-sparse$(call SPARSE_SFX,$(1),)/$(SPARSE_VEC_MAP)/libapq_core.a
	$$(CC) $$(CFLAGS) $$^ -o $$@

$(call SPARSE_ARM_DIR,$(1),)/$(SPARSE_VEC_MAP)/obj/vec_data.o: $(wildcard tests/vectors/sparse-q$(1)/*.vec)
$(call SPARSE_ARM_DIR,$(1),)/$(SPARSE_VEC_MAP)/obj/vec_%.o: ARM_CFLAGS += $(SPARSE_VEC_DEFS) -Itests/vectors/sparse-q$(1)

$(call SPARSE_ARM_DIR,$(1),)/$(SPARSE_VEC_MAP)/apq_vectors.elf: $(patsubst %,$(call SPARSE_ARM_DIR,$(1),)/$(SPARSE_VEC_MAP)/obj/%.o,startup vec_main_arm vec_run vec_data semihost) $(call SPARSE_ARM_DIR,$(1),)/$(SPARSE_VEC_MAP)/libapq_core.a firmware/arm/$(ARM_PART).ld
	$$(ARM_CC) $$(ARM_LDFLAGS) -T$(ARM_PART).ld -Wl,-Map=$$@.map $$(filter %.o %.a,$$^) -o $$@
	@bad=$$$$($$(ARM_NM) $$@ | grep -E ' ($(ARM_BANNED))$$$$' || true); \
	  if [ -n "$$$$bad" ]; then rm -f $$@; echo "error: image contains float helpers or the heap:" $$$$bad >&2; exit 1; fi
endef
$(eval $(call SPARSE_VEC_RULES,32))
$(eval $(call SPARSE_VEC_RULES,16))

# ---- the host core with the stack-usage flags, for the size report -------------
define SPARSE_SU_RULES
# $(1) map, $(2) Q bits
build/arm-host/sparse-q$(2)/$(1)/su/%.o: firmware/%.c $(SPARSE_HDRS) build/maps/$(1)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $$(CORE_FLAGS) $(SU_FLAGS) $(call SPARSE_DEFS,$(2),) -Ifirmware -Ibuild/maps/$(1) -c $$< -o $$@

build/arm-host/sparse-q$(2)/$(1)/su/sizes.o: firmware/arm/sizes.c $(SPARSE_HDRS) build/maps/$(1)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) -fno-common $(call SPARSE_DEFS,$(2),) -Ifirmware -Ibuild/maps/$(1) -c $$< -o $$@

SPARSE_HOST_SIZE_INPUTS += $(patsubst %,build/arm-host/sparse-q$(2)/$(1)/su/%.o,apq apq_link rng sizes) build/maps-sparse$(call SPARSE_SFX,$(2),)/$(1)/libapq_core.a
endef
$(foreach m,$(MAPS),$(foreach q,32 16,$(eval $(call SPARSE_SU_RULES,$(m),$(q)))))
# make size QSTORE=sparse reports the default-slot builds only.
SPARSE_ARM_SIZE_DEFAULT := $(filter $(foreach m,$(MAPS),build/arm-sparse/$(m)/% build/arm-sparse-q16/$(m)/%),$(SPARSE_ARM_SIZE_INPUTS))

# ---- targets (with QSTORE=sparse, the ones of arm.mk) ---------------------------
SPARSE_ARM_QDIR := $(call SPARSE_ARM_DIR,$(QBITS),$(APQ_SLOTS))
SPARSE_IMAGES := 23x23 31x31

firmware-arm-sparse: deps arm-toolchain $(patsubst %,$(SPARSE_ARM_QDIR)/%/libapq_core.a,$(MAPS)) $(patsubst %,$(SPARSE_ARM_QDIR)/%/apq_robot.elf,$(SPARSE_IMAGES)) $(patsubst %,$(SPARSE_ARM_QDIR)/%/fit-$(ARM_PART).txt,$(MAPS))
	@for m in $(SPARSE_IMAGES); do echo "$$m ($(SPARSE_ARM_QDIR)):"; $(ARM_SIZE) $(SPARSE_ARM_QDIR)/$$m/apq_robot.elf; done
	@for m in $(MAPS); do echo "$$m: sparse image for $(ARM_PART): $$(cat $(SPARSE_ARM_QDIR)/$$m/fit-$(ARM_PART).txt)"; done

size-sparse: deps arm-toolchain $(SPARSE_ARM_SIZE_DEFAULT) $(SPARSE_HOST_SIZE_INPUTS)
	@python3 firmware/arm/size_report.py --store sparse --maps "$(MAPS)" --part $(ARM_PART) --fit "$(ARM_FIT_LDS)" --stack-reserve $(ARM_STACK) \
	  --entries "$(CORE_ENTRY)" --arm-prefix $(ARM_PREFIX)

vectors-sparse: deps build/arm-host/sparse-q$(QBITS)/apq_vecgen
	@mkdir -p tests/vectors/sparse-q$(QBITS)
	build/arm-host/sparse-q$(QBITS)/apq_vecgen maps/$(SPARSE_VEC_MAP).map tests/vectors/sparse-q$(QBITS)

test-firmware-arm-sparse: deps arm-toolchain qemu-arm-tool build/arm-host/sparse-q$(QBITS)/apq_vecrun $(call SPARSE_ARM_DIR,$(QBITS),)/$(SPARSE_VEC_MAP)/apq_vectors.elf
	build/arm-host/sparse-q$(QBITS)/apq_vecrun
	timeout 120 $(QEMU_ARM) $(QEMU_ARGS) -kernel $(call SPARSE_ARM_DIR,$(QBITS),)/$(SPARSE_VEC_MAP)/apq_vectors.elf

ifeq ($(QSTORE),sparse)
firmware-arm: firmware-arm-sparse
size: size-sparse
vectors: vectors-sparse
test-firmware-arm: test-firmware-arm-sparse
endif

# ---- bench: the sparse runners and the plain float baseline --------------------
build/bench/apq_float_baseline: bench/float_baseline.c build/obj/host/proc_util.o $(SIM_CORE_OBJ) build/obj/firmware/rng.o build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(INC) bench/float_baseline.c build/obj/host/proc_util.o $(SIM_CORE_OBJ) build/obj/firmware/rng.o $(CCD_LIBS) -lm -o $@
bench: build/bench/apq_float_baseline
