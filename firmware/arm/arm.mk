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

ARM_HDRS   := $(wildcard firmware/*.h firmware/arm/*.h)
ARM_CORE_MAPS := $(MAPS)
VEC_MAP    := 5x5

.PHONY: arm-toolchain qemu-arm-tool firmware-arm size vectors test-firmware-arm batch-q16 compare-qbits

arm-toolchain:
	@if ! command -v $(ARM_CC) >/dev/null 2>&1 || ! test -f /usr/lib/arm-none-eabi/include/string.h; then \
	  echo "installing the ARM toolchain:" $(ARM_PKGS); \
	  if [ "$$(id -u)" != 0 ]; then echo "error: need root for apt-get install $(ARM_PKGS)" >&2; exit 1; fi; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $(ARM_PKGS) >/dev/null; \
	fi

qemu-arm-tool:
	@if ! command -v $(QEMU_ARM) >/dev/null 2>&1; then \
	  echo "installing" $(QEMU_PKGS); \
	  if [ "$$(id -u)" != 0 ]; then echo "error: need root for apt-get install $(QEMU_PKGS)" >&2; exit 1; fi; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $(QEMU_PKGS) >/dev/null; \
	fi

# ---- host 16-bit build (batch runner) ---------------------------------------
# $(1) map. The ROM and map config are the 32-bit build's (the ROM stays
# Q16.16; the 16-bit agent rounds it when it loads it).
define HOST_Q16_RULES
build/maps-q16/$(1)/obj/%.o: firmware/%.c $(wildcard firmware/*.h) build/maps/$(1)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $$(CORE_FLAGS) -DAPQ_Q_BITS=16 -Ifirmware -Ibuild/maps/$(1) -c $$< -o $$@

build/maps-q16/$(1)/obj/apq_rom.o: build/maps/$(1)/apq_rom.c build/maps/$(1)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $$(CORE_FLAGS) -DAPQ_Q_BITS=16 -Ifirmware -Ibuild/maps/$(1) -c $$< -o $$@

build/maps-q16/$(1)/libapq_core.a: build/maps-q16/$(1)/obj/apq.o build/maps-q16/$(1)/obj/apq_link.o build/maps-q16/$(1)/obj/apq_rom.o build/obj/firmware/rng.o
	@bad=$$$$(nm -u $$^ | grep -E '\b(malloc|calloc|realloc|free|__(add|sub|mul|div)[sdt]f3|__float[a-z]*|__fix[a-z]*)\b' || true); \
	  if [ -n "$$$$bad" ]; then echo "error: firmware core uses the heap or floating point: $$$$bad" >&2; exit 1; fi
	@rm -f $$@ && ar rcs $$@ $$^

build/maps-q16/$(1)/obj/%.o: sim/%.c $(wildcard firmware/*.h sim/*.h) build/maps/$(1)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) -DAPQ_Q_BITS=16 $$(INC) -Ibuild/maps/$(1) -c $$< -o $$@

build/maps-q16/$(1)/apq_batch: $$(patsubst %,build/maps-q16/$(1)/obj/%.o,$$(SIM_AGENT)) build/obj/sim/batch_pool.o build/maps-q16/$(1)/libapq_core.a build/obj/host/proc_params.o build/obj/host/proc_util.o $$(SIM_CORE_OBJ)
	$$(CC) $$(CFLAGS) $$^ $$(CCD_LIBS) -lm -o $$@
endef
$(foreach m,$(MAPS),$(eval $(call HOST_Q16_RULES,$(m))))

batch-q16: deps $(patsubst %,build/maps-q16/%/apq_batch,$(MAPS)) ## build the 16-bit-Q batch runners build/maps-q16/<map>/apq_batch

# ---- ARM builds ----------------------------------------------------------------
# $(1) map, $(2) Q bits, $(3) build directory.
define ARM_RULES
$(3)/obj/%.o: firmware/%.c $(ARM_HDRS) build/maps/$(1)/apq_map_config.h | arm-toolchain
	@mkdir -p $$(@D)
	$$(ARM_CC) $$(ARM_CFLAGS) -DAPQ_Q_BITS=$(2) -Ifirmware -Ibuild/maps/$(1) -c $$< -o $$@

$(3)/obj/%.o: firmware/arm/%.c $(ARM_HDRS) firmware/arm/vec_set.inc build/maps/$(1)/apq_map_config.h $(wildcard tests/vectors/q$(2)/*.vec) | arm-toolchain
	@mkdir -p $$(@D)
	$$(ARM_CC) $$(ARM_CFLAGS) -DAPQ_Q_BITS=$(2) -Ifirmware -Ifirmware/arm -Ibuild/maps/$(1) -Itests/vectors/q$(2) -c $$< -o $$@

$(3)/obj/apq_rom.o: build/maps/$(1)/apq_rom.c build/maps/$(1)/apq_map_config.h | arm-toolchain
	@mkdir -p $$(@D)
	$$(ARM_CC) $$(ARM_CFLAGS) -DAPQ_Q_BITS=$(2) -Ifirmware -Ibuild/maps/$(1) -c $$< -o $$@

# The core: the agent, the fixed-point code, the RNG, the ROM heuristic.
$(3)/libapq_core.a: $(3)/obj/apq.o $(3)/obj/apq_link.o $(3)/obj/apq_rom.o $(3)/obj/rng.o
	@bad=$$$$($$(ARM_NM) $$^ | grep -E ' ($(ARM_BANNED))$$$$' || true); \
	  if [ -n "$$$$bad" ]; then echo "error: ARM core uses floating point or the heap:" $$$$bad >&2; exit 1; fi
	@rm -f $$@ && $(ARM_PREFIX)ar rcs $$@ $$^
	@echo "built $$@"

# The robot image for the part; for a map whose agent does not fit the
# link fails with "region RAM overflowed" (see $(3)/fit-*.txt, make size).
$(3)/apq_robot.elf: $(3)/obj/startup.o $(3)/obj/robot_fw.o $(3)/obj/port_stub.o $(3)/libapq_core.a firmware/arm/$(ARM_PART).ld firmware/arm/apq_sections.ld
	$$(ARM_CC) $$(ARM_LDFLAGS) -T$(ARM_PART).ld -Wl,-Map=$$@.map $$(filter %.o %.a,$$^) -o $$@
	@bad=$$$$($$(ARM_NM) $$@ | grep -E ' ($(ARM_BANNED))$$$$' || true); \
	  if [ -n "$$$$bad" ]; then rm -f $$@; echo "error: image contains float helpers or the heap:" $$$$bad >&2; exit 1; fi

# Link attempts against each RAM budget: never fail, record the outcome.
$(3)/fit-%.txt: $(3)/obj/startup.o $(3)/obj/robot_fw.o $(3)/obj/port_stub.o $(3)/libapq_core.a firmware/arm/%.ld firmware/arm/apq_sections.ld
	@mkdir -p $(3)/fit
	@if $$(ARM_CC) $$(ARM_LDFLAGS) -T$$*.ld $$(filter %.o %.a,$$^) -o $(3)/fit/$$*.elf 2>$(3)/fit/$$*.log; then \
	  echo "ok" > $$@; else echo "no $$$$(grep -oE "region .RAM. overflowed by [0-9]+ bytes" $(3)/fit/$$*.log | head -1)" > $$@; fi

# Sizes of the agent's parts for nm -S (never linked).
$(3)/obj/sizes.o: firmware/arm/sizes.c $(ARM_HDRS) build/maps/$(1)/apq_map_config.h | arm-toolchain
	@mkdir -p $$(@D)
	$$(ARM_CC) $$(ARM_CFLAGS) -DAPQ_Q_BITS=$(2) -Ifirmware -Ibuild/maps/$(1) -c $$< -o $$@

ARM_SIZE_INPUTS += $(3)/libapq_core.a $(3)/obj/sizes.o $(3)/obj/robot_fw.o $(3)/obj/startup.o $(3)/obj/port_stub.o $(patsubst %,$(3)/fit-%.txt,$(ARM_FIT_LDS))
endef
$(foreach m,$(MAPS),$(eval $(call ARM_RULES,$(m),32,build/arm/$(m))))
$(foreach m,$(MAPS),$(eval $(call ARM_RULES,$(m),16,build/arm-q16/$(m))))

ARM_DIR = build/arm$(if $(filter 16,$(1)),-q16)

# The vector image: the 5x5 core replaying tests/vectors/q<B>/ (QEMU).
define ARM_VEC_RULES
$(call ARM_DIR,$(1))/$(VEC_MAP)/apq_vectors.elf: $(patsubst %,$(call ARM_DIR,$(1))/$(VEC_MAP)/obj/%.o,startup vec_main_arm vec_run vec_data semihost) $(call ARM_DIR,$(1))/$(VEC_MAP)/libapq_core.a firmware/arm/$(ARM_PART).ld
	$$(ARM_CC) $$(ARM_LDFLAGS) -T$(ARM_PART).ld -Wl,-Map=$$@.map $$(filter %.o %.a,$$^) -o $$@
	@bad=$$$$($$(ARM_NM) $$@ | grep -E ' ($(ARM_BANNED))$$$$' || true); \
	  if [ -n "$$$$bad" ]; then rm -f $$@; echo "error: image contains float helpers or the heap:" $$$$bad >&2; exit 1; fi
endef
$(eval $(call ARM_VEC_RULES,32))
$(eval $(call ARM_VEC_RULES,16))

# ---- host tools: vectors and stack analysis of the host core --------------------
HOST_LIB = $(if $(filter 16,$(1)),build/maps-q16/$(2)/libapq_core.a,build/maps/$(2)/libapq_core.a)
define HOST_ARM_TOOLS
build/arm-host/q$(1)/obj/%.o: firmware/arm/%.c $(ARM_HDRS) $(wildcard sim/*.h) firmware/arm/vec_set.inc build/maps/$(VEC_MAP)/apq_map_config.h $(wildcard tests/vectors/q$(1)/*.vec)
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) -DAPQ_Q_BITS=$(1) $$(INC) -Ifirmware/arm -Ibuild/maps/$(VEC_MAP) -Itests/vectors/q$(1) -c $$< -o $$@

build/arm-host/q$(1)/obj/sim_drive.o: sim/sim_drive.c $(wildcard firmware/*.h sim/*.h) build/maps/$(VEC_MAP)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) -DAPQ_Q_BITS=$(1) $$(INC) -Ibuild/maps/$(VEC_MAP) -c $$< -o $$@

build/arm-host/q$(1)/apq_vecgen: build/arm-host/q$(1)/obj/vecgen.o build/arm-host/q$(1)/obj/sim_drive.o $(call HOST_LIB,$(1),$(VEC_MAP)) $$(SIM_CORE_OBJ) build/obj/host/proc_params.o build/obj/host/proc_util.o
	$$(CC) $$(CFLAGS) $$^ $$(CCD_LIBS) -lm -o $$@

build/arm-host/q$(1)/apq_vecrun: build/arm-host/q$(1)/obj/vec_main_host.o build/arm-host/q$(1)/obj/vec_run.o build/arm-host/q$(1)/obj/vec_data.o $(call HOST_LIB,$(1),$(VEC_MAP))
	$$(CC) $$(CFLAGS) $$^ -o $$@
endef
$(eval $(call HOST_ARM_TOOLS,32))
$(eval $(call HOST_ARM_TOOLS,16))

# The host core again with the stack-usage flags, for make size only.
define HOST_SU_RULES
build/arm-host/q$(2)/$(1)/su/%.o: firmware/%.c $(wildcard firmware/*.h) build/maps/$(1)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $$(CORE_FLAGS) $(SU_FLAGS) -DAPQ_Q_BITS=$(2) -Ifirmware -Ibuild/maps/$(1) -c $$< -o $$@

build/arm-host/q$(2)/$(1)/su/sizes.o: firmware/arm/sizes.c $(wildcard firmware/*.h) build/maps/$(1)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) -fno-common -DAPQ_Q_BITS=$(2) -Ifirmware -Ibuild/maps/$(1) -c $$< -o $$@

HOST_SIZE_INPUTS += $(patsubst %,build/arm-host/q$(2)/$(1)/su/%.o,apq apq_link rng sizes) $(call HOST_LIB,$(2),$(1))
endef
$(foreach m,$(MAPS),$(eval $(call HOST_SU_RULES,$(m),32)))
$(foreach m,$(MAPS),$(eval $(call HOST_SU_RULES,$(m),16)))

# ---- targets ------------------------------------------------------------------
ARM_QDIR := $(call ARM_DIR,$(QBITS))

firmware-arm: deps arm-toolchain $(patsubst %,$(ARM_QDIR)/%/libapq_core.a,$(MAPS)) $(ARM_QDIR)/$(VEC_MAP)/apq_robot.elf $(patsubst %,$(ARM_QDIR)/%/fit-$(ARM_PART).txt,$(MAPS)) ## build the core for a Cortex-M4 (QBITS=32|16) and the 5x5 image for the STM32F407VG
	@$(ARM_SIZE) $(ARM_QDIR)/$(VEC_MAP)/apq_robot.elf
	@for m in $(MAPS); do echo "$$m: image for $(ARM_PART): $$(cat $(ARM_QDIR)/$$m/fit-$(ARM_PART).txt)"; done

size: deps arm-toolchain $(ARM_SIZE_INPUTS) $(HOST_SIZE_INPUTS) ## print flash, RAM and worst-case stack of the core, host and ARM, 5x5 and 23x23, Q 32 and 16 bits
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
