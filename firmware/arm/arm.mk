# firmware/arm/arm.mk - the robot core as Cortex-M4 firmware, its size and
# stack budget, the 16-bit Q option, and the host/ARM vector test.
# Included by the top-level Makefile. firmware/README.md explains the
# memory map and the numbers `make size` prints.
#
#   build/arm/<map>/        ARM build, 32-bit Q (libapq_core.a, images)
#   build/arm-q16/<map>/    ARM build, 16-bit Q
#   build/maps-q16/<map>/   host build, 16-bit Q (libapq_core.a, apq_batch)
#   build/arm-host/q<B>/    host tools: vector generator and runner, stack
#                           analysis objects of the host core

QBITS ?= 32
ifeq ($(filter $(QBITS),16 32),)
$(error QBITS must be 16 or 32, not '$(QBITS)')
endif

ARM_PREFIX := arm-none-eabi-
ARM_CC     := $(ARM_PREFIX)gcc
ARM_NM     := $(ARM_PREFIX)nm
ARM_SIZE   := $(ARM_PREFIX)size
ARM_PKGS   := gcc-arm-none-eabi binutils-arm-none-eabi libnewlib-arm-none-eabi
QEMU_PKGS  := qemu-system-arm
QEMU_ARM   := qemu-system-arm
# QEMU's netduinoplus2 is an STM32F405 (Cortex-M4, the STM32F407VG's memory
# map); semihosting output goes to stdout, SYS_EXIT gives the exit code.
QEMU_ARGS  := -M netduinoplus2 -display none -monitor none -serial none -chardev stdio,id=semi \
  -semihosting-config enable=on,target=native,chardev=semi
# The part the image is linked for (firmware/arm/stm32f407vg.ld), and the
# RAM classes make size checks the image against.
ARM_PART   := stm32f407vg
ARM_FIT_LDS := stm32f407vg ram64k ram32k
ARM_STACK  := 2048
ARM_ARCH   := -mcpu=cortex-m4 -mthumb -mfloat-abi=soft
# No VLAs and bounded frames: -Wstack-usage makes an unbounded frame an
# error; -fstack-usage/-fcallgraph-info give make size its stack numbers.
SU_FLAGS   := -fstack-usage -fcallgraph-info=su -Wstack-usage=512 -Wvla
ARM_CFLAGS := -std=c11 -O2 -g $(WARN) $(ARM_ARCH) -ffunction-sections -fdata-sections -fno-common $(SU_FLAGS)
ARM_LDFLAGS := $(ARM_ARCH) -nostartfiles --specs=nano.specs -Wl,--gc-sections -Lfirmware/arm \
  -Wl,--defsym=APQ_STACK_SIZE=$(ARM_STACK)
# What the ARM core and images may not contain: float helpers and the heap.
ARM_BANNED := __aeabi_[fd][a-z0-9]*|__aeabi_u?[il]2[fd]|__(add|sub|mul|div)[sd]f3|__float[a-z]*|__fix[a-z]*|malloc|calloc|realloc|free|_sbrk|_sbrk_r|_malloc_r
CORE_ENTRY := apq_init apq_step apq_link_on_step apq_link_init apq_q_checksum apq_params_check

VEC_MAP    := 5x5

.PHONY: arm-toolchain qemu-arm-tool firmware-arm size vectors test-firmware-arm batch-q16 compare-qbits

arm-toolchain: ## install the ARM cross toolchain if missing (as root)
	@if ! command -v $(ARM_CC) >/dev/null 2>&1 || ! test -f /usr/lib/arm-none-eabi/include/string.h; then \
	  echo "installing the ARM toolchain:" $(ARM_PKGS); \
	  if [ "$$(id -u)" != 0 ]; then echo "error: need root for apt-get install $(ARM_PKGS)" >&2; exit 1; fi; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $(ARM_PKGS) >/dev/null; \
	fi

qemu-arm-tool: ## install qemu-system-arm if missing (as root)
	@if ! command -v $(QEMU_ARM) >/dev/null 2>&1; then \
	  echo "installing" $(QEMU_PKGS); \
	  if [ "$$(id -u)" != 0 ]; then echo "error: need root for apt-get install $(QEMU_PKGS)" >&2; exit 1; fi; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $(QEMU_PKGS) >/dev/null; \
	fi

# ---- ARM builds ----------------------------------------------------------------
# The ARM toolchain for the VARIANT macro (Makefile, "build variants").
CORE_CC_arm = $(ARM_CC) $(ARM_CFLAGS)
AR_arm      = $(ARM_PREFIX)ar
TOOL_arm    = arm-toolchain
# The ARM objects' flags stamp, like build/.cflags for the host ones.
$(call stamp,build/.armflags,$(ARM_CC) $(ARM_CFLAGS) $(DEPFLAGS))
build/.armflags:
	@mkdir -p $(@D) && echo '$(ARM_CC) $(ARM_CFLAGS) $(DEPFLAGS)' > $@
FLAGS_arm   = build/.armflags
rng_arm     = $(1)/obj/rng.o
banned_arm  = $(ARM_NM) $(1) | grep -E ' ($(ARM_BANNED))$$'
arm_qbits   = $(patsubst -DAPQ_Q_BITS=%,%,$(filter -DAPQ_Q_BITS=%,$(1)))

# The images of a core: $(1) DIR, $(2) ROMDIR, $(3) DEFINES (with -DAPQ_Q_BITS=B).
define LINK_arm_images
$(1)/obj/%.o: firmware/arm/%.c build/.armflags | $(2)/apq_map_config.h arm-toolchain
	@mkdir -p $$(@D)
	$$(ARM_CC) $$(ARM_CFLAGS) $(3) -Ifirmware -Ifirmware/arm -I$(2) -Itests/vectors/q$(call arm_qbits,$(3)) $$(DEPFLAGS) -c $$< -o $$@

# The robot image for the part; for a map whose agent does not fit the
# link fails with "region RAM overflowed" (see $(1)/fit-*.txt, make size).
$(1)/apq_robot.elf: $(1)/obj/startup.o $(1)/obj/robot_fw.o $(1)/obj/port_stub.o $(1)/libapq_core.a firmware/arm/$(ARM_PART).ld firmware/arm/apq_sections.ld
	$$(ARM_CC) $$(ARM_LDFLAGS) -T$(ARM_PART).ld -Wl,-Map=$$@.map $$(filter %.o %.a,$$^) -o $$@
	$$(call forbid_heap_and_float,arm,$$@)

# Link attempts against each RAM budget: never fail, record the outcome.
$(1)/fit-%.txt: $(1)/obj/startup.o $(1)/obj/robot_fw.o $(1)/obj/port_stub.o $(1)/libapq_core.a firmware/arm/%.ld firmware/arm/apq_sections.ld
	@mkdir -p $(1)/fit
	@if $$(ARM_CC) $$(ARM_LDFLAGS) -T$$*.ld $$(filter %.o %.a,$$^) -o $(1)/fit/$$*.elf 2>$(1)/fit/$$*.log; then \
	  echo "ok" > $$@; else echo "no $$$$(grep -oE "region .RAM. overflowed by [0-9]+ bytes" $(1)/fit/$$*.log | head -1)" > $$@; fi

endef

# The vector image: the core replaying tests/vectors/q<B>/ (QEMU); VEC_MAP only.
define LINK_arm_vectors
$(1)/apq_vectors.elf: $(patsubst %,$(1)/obj/%.o,startup vec_main_arm vec_run vec_data semihost) $(1)/libapq_core.a firmware/arm/$(ARM_PART).ld
	$$(ARM_CC) $$(ARM_LDFLAGS) -T$(ARM_PART).ld -Wl,-Map=$$@.map $$(filter %.o %.a,$$^) -o $$@
	$$(call forbid_heap_and_float,arm,$$@)

endef

ARM_PROGRAMS = arm_images $(if $(filter $(VEC_MAP),$(1)),arm_vectors)
# build/arm/<map>, build/arm-q16/<map>: the Cortex-M4 core, 32- and 16-bit Q; ROM from build/maps/<map>.
$(foreach m,$(ALL_MAPS),$(eval $(call VARIANT,build/arm/$(m),build/maps/$(m),arm,-DAPQ_Q_BITS=32,$(call ARM_PROGRAMS,$(m)))))
$(foreach m,$(ALL_MAPS),$(eval $(call VARIANT,build/arm-q16/$(m),build/maps/$(m),arm,-DAPQ_Q_BITS=16,$(call ARM_PROGRAMS,$(m)))))

ARM_DIR = build/arm$(if $(filter 16,$(1)),-q16)

batch-q16: deps map-notes $(patsubst %,build/maps-q16/%/apq_batch,$(MAPS)) ## build the 16-bit-Q batch runners build/maps-q16/<map>/apq_batch

# ---- host tools: vectors and stack analysis of the host core --------------------
HOST_LIB = $(if $(filter 16,$(1)),build/maps-q16/$(2)/libapq_core.a,build/maps/$(2)/libapq_core.a)
define HOST_ARM_TOOLS
build/arm-host/q$(1)/obj/%.o: firmware/arm/%.c build/.cflags | build/maps/$(VEC_MAP)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) -DAPQ_Q_BITS=$(1) $$(INC) -Ifirmware/arm -Ibuild/maps/$(VEC_MAP) -Itests/vectors/q$(1) $$(DEPFLAGS) -c $$< -o $$@

build/arm-host/q$(1)/obj/sim_drive.o: sim/sim_drive.c build/.cflags | build/maps/$(VEC_MAP)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) -DAPQ_Q_BITS=$(1) $$(INC) -Ibuild/maps/$(VEC_MAP) $$(DEPFLAGS) -c $$< -o $$@

build/arm-host/q$(1)/apq_vecgen: build/arm-host/q$(1)/obj/vecgen.o build/arm-host/q$(1)/obj/sim_drive.o $(call HOST_LIB,$(1),$(VEC_MAP)) $$(SIM_CORE_OBJ) build/obj/host/proc_params.o build/obj/host/proc_util.o
	$$(CC) $$(CFLAGS) $$^ $$(CCD_LIBS) -lm -o $$@

build/arm-host/q$(1)/apq_vecrun: build/arm-host/q$(1)/obj/vec_main_host.o build/arm-host/q$(1)/obj/vec_run.o build/arm-host/q$(1)/obj/vec_data.o $(call HOST_LIB,$(1),$(VEC_MAP))
	$$(CC) $$(CFLAGS) $$^ -o $$@
endef
$(eval $(call HOST_ARM_TOOLS,32))
$(eval $(call HOST_ARM_TOOLS,16))

# The host core again with the stack-usage flags, for make size only.
define HOST_SU_RULES
build/arm-host/q$(2)/$(1)/su/%.o: firmware/%.c build/.cflags | build/maps/$(1)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $$(CORE_FLAGS) $(SU_FLAGS) -DAPQ_Q_BITS=$(2) -Ifirmware -Ibuild/maps/$(1) $$(DEPFLAGS) -c $$< -o $$@

build/arm-host/q$(2)/$(1)/su/sizes.o: firmware/arm/sizes.c build/.cflags | build/maps/$(1)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) -fno-common -DAPQ_Q_BITS=$(2) -Ifirmware -Ibuild/maps/$(1) $$(DEPFLAGS) -c $$< -o $$@

endef
$(foreach m,$(ALL_MAPS),$(eval $(call HOST_SU_RULES,$(m),32)))
$(foreach m,$(ALL_MAPS),$(eval $(call HOST_SU_RULES,$(m),16)))

# ---- targets ------------------------------------------------------------------
ARM_QDIR := $(call ARM_DIR,$(QBITS))

# The image of VEC_MAP (5x5), when maps/ has it, as the example.
ARM_IMAGE := $(if $(filter $(VEC_MAP),$(MAPS)),$(ARM_QDIR)/$(VEC_MAP)/apq_robot.elf)

firmware-arm: deps map-notes arm-toolchain $(patsubst %,$(ARM_QDIR)/%/libapq_core.a,$(MAPS)) $(ARM_IMAGE) $(patsubst %,$(ARM_QDIR)/%/fit-$(ARM_PART).txt,$(MAPS)) ## build the core of every map for a Cortex-M4 (QBITS=32|16), its link for the STM32F407VG and the 5x5 image
	@$(if $(ARM_IMAGE),$(ARM_SIZE) $(ARM_IMAGE))
	@for m in $(MAPS); do echo "$$m: image for $(ARM_PART): $$(cat $(ARM_QDIR)/$$m/fit-$(ARM_PART).txt)"; done

# What make size reads, per map: the ARM cores, sizes.o (the agent's parts for
# nm -S, never linked), the image objects and link attempts; the host cores
# and their stack-usage objects.
SIZE_INPUTS = $(foreach m,$(MAPS),$(foreach d,build/arm/$(m) build/arm-q16/$(m),$(d)/libapq_core.a \
    $(patsubst %,$(d)/obj/%.o,sizes robot_fw startup port_stub) $(patsubst %,$(d)/fit-%.txt,$(ARM_FIT_LDS))) \
  $(foreach q,32 16,$(patsubst %,build/arm-host/q$(q)/$(m)/su/%.o,apq apq_link rng sizes) $(call HOST_LIB,$(q),$(m))))

size: deps map-notes arm-toolchain $(SIZE_INPUTS) ## print flash, RAM and worst-case stack of the core of every map: host and ARM, Q 32 and 16 bits
	@python3 firmware/arm/size_report.py --maps "$(MAPS)" --part $(ARM_PART) --fit "$(ARM_FIT_LDS)" --stack-reserve $(ARM_STACK) \
	  --entries "$(CORE_ENTRY)" --arm-prefix $(ARM_PREFIX)

vectors: deps build/arm-host/q$(QBITS)/apq_vecgen ## regenerate tests/vectors/q$(QBITS)/ from the host build (after a deliberate change of the core)
	@mkdir -p tests/vectors/q$(QBITS)
	build/arm-host/q$(QBITS)/apq_vecgen maps/$(VEC_MAP).map tests/vectors/q$(QBITS)

test-firmware-arm: deps arm-toolchain qemu-arm-tool build/arm-host/q$(QBITS)/apq_vecrun $(ARM_QDIR)/$(VEC_MAP)/apq_vectors.elf ## replay the core's vectors on the host and on the Cortex-M4 under QEMU
	build/arm-host/q$(QBITS)/apq_vecrun
	timeout 60 $(QEMU_ARM) $(QEMU_ARGS) -kernel $(ARM_QDIR)/$(VEC_MAP)/apq_vectors.elf

compare-qbits: build batch-q16 ## learning with 16- vs 32-bit Q tables: both maps, both inits, SEEDS (default 1-10)
	@bash firmware/arm/compare_qbits.sh "$(or $(SEEDS),1-10)" "$(TRIALS)" "$(MAPS)"
include firmware/arm/qemu.mk
