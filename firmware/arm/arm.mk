# firmware/arm/arm.mk - the robot core as Cortex-M4 firmware, its size and
# stack budget, the 16-bit Q option, and the host/ARM vector test.
# Included by the top-level Makefile. firmware/README.md explains the
# memory map and the numbers `make size` prints.
#
#   build/arm/<map>/        ARM build, 32-bit Q (libapq_core.a, images)
#   build/arm-q16/<map>/    ARM build, 16-bit Q
#   build/arm-sparse[-q16][-s<N>]/<map>/  the same with the sparse Q store
#                           (QSTORE=sparse, firmware/qstore.mk)
#   build/maps-q16/<map>/   host build, 16-bit Q (libapq_core.a, apq_batch)
#   build/arm-host/[sparse-]q<B>/  host tools: vector generator and runner, stack
#                           analysis objects of the host core
#
# firmware-arm, size, vectors and test-firmware-arm build and check the store
# QSTORE names (dense by default): the dense core's vectors are 5x5's
# (tests/vectors/q<B>/), the sparse core's 23x23's (tests/vectors/sparse-q<B>/).
# firmware/arm/qemu.mk (included below) adds the serial robot image to every
# ARM build and the bridge that puts it into a live LCM run.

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

# The map of each store's vectors and example image.
VEC_MAP_dense  := 5x5
VEC_MAP_sparse := 23x23
VEC_MAP    := $(VEC_MAP_$(QSTORE))

.PHONY: arm-toolchain qemu-arm-tool firmware-arm size vectors test-firmware-arm batch-q16 compare-qbits

arm-toolchain: ## install the ARM cross toolchain if missing (as root)
	@if ! command -v $(ARM_CC) >/dev/null 2>&1 || ! test -f /usr/lib/arm-none-eabi/include/string.h; then \
	  echo "installing the ARM toolchain:" $(ARM_PKGS); \
	  if [ "$$(id -u)" != 0 ]; then echo "error: need root for apt-get install $(ARM_PKGS)" >&2; exit 1; fi; \
	  $(call apt_install,--no-install-recommends $(ARM_PKGS)); \
	fi

qemu-arm-tool: ## install qemu-system-arm if missing (as root)
	@if ! command -v $(QEMU_ARM) >/dev/null 2>&1; then \
	  echo "installing" $(QEMU_PKGS); \
	  if [ "$$(id -u)" != 0 ]; then echo "error: need root for apt-get install $(QEMU_PKGS)" >&2; exit 1; fi; \
	  $(call apt_install,--no-install-recommends $(QEMU_PKGS)); \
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
# The store named by a variant's DEFINES, and where its vectors are.
arm_store   = $(if $(filter -DAPQ_QSTORE_SPARSE=1,$(1)),sparse,dense)
vec_dir     = tests/vectors/$(if $(filter sparse,$(2)),sparse-)q$(1)

# The images of a core: $(1) DIR, $(2) ROMDIR, $(3) DEFINES (with -DAPQ_Q_BITS=B).
define LINK_arm_images
$(1)/obj/%.o: firmware/arm/%.c build/.armflags | $(2)/apq_map_config.h arm-toolchain
	@mkdir -p $$(@D)
	$$(ARM_CC) $$(ARM_CFLAGS) $(3) -Ifirmware -Ifirmware/arm -I$(2) -I$(call vec_dir,$(call arm_qbits,$(3)),$(call arm_store,$(3))) $$(DEPFLAGS) -c $$< -o $$@

# The robot image for the part; for a map whose agent does not fit the
# link fails with "region RAM overflowed" (see $(1)/fit-*.txt, make size).
$(1)/apq_robot.elf: $(1)/obj/startup.o $(1)/obj/robot_main_arm.o $(1)/obj/robot_fw.o $(1)/obj/port_stub.o $(1)/libapq_core.a firmware/arm/$(ARM_PART).ld firmware/arm/apq_sections.ld
	$$(ARM_CC) $$(ARM_LDFLAGS) -T$(ARM_PART).ld -Wl,-Map=$$@.map $$(filter %.o %.a,$$^) -o $$@
	$$(call forbid_heap_and_float,arm,$$@)

# Link attempts against each RAM budget: never fail, record the outcome.
$(1)/fit-%.txt: $(1)/obj/startup.o $(1)/obj/robot_main_arm.o $(1)/obj/robot_fw.o $(1)/obj/port_stub.o $(1)/libapq_core.a firmware/arm/%.ld firmware/arm/apq_sections.ld
	@mkdir -p $(1)/fit
	@if $$(ARM_CC) $$(ARM_LDFLAGS) -T$$*.ld $$(filter %.o %.a,$$^) -o $(1)/fit/$$*.elf 2>$(1)/fit/$$*.log; then \
	  echo "ok" > $$@; else echo "no $$$$(grep -oE "region .RAM. overflowed by [0-9]+ bytes" $(1)/fit/$$*.log | head -1)" > $$@; fi

endef

# The vector image: the core replaying its store's vectors (QEMU); VEC_MAP_<store> only.
define LINK_arm_vectors
$(1)/apq_vectors.elf: $(patsubst %,$(1)/obj/%.o,startup vec_main_arm vec_run vec_data semihost) $(1)/libapq_core.a firmware/arm/$(ARM_PART).ld
	$$(ARM_CC) $$(ARM_LDFLAGS) -T$(ARM_PART).ld -Wl,-Map=$$@.map $$(filter %.o %.a,$$^) -o $$@
	$$(call forbid_heap_and_float,arm,$$@)

endef

ARM_DIR = build/arm$(if $(filter 16,$(1)),-q16)
# The ARM build directory of QSTORE, QBITS (and APQ_SLOTS for the sparse store).
ARM_STORE_DIR = $(if $(filter sparse,$(QSTORE)),build/arm-sparse$(call SPARSE_SFX,$(QBITS),$(APQ_SLOTS)),$(call ARM_DIR,$(QBITS)))

# The serial robot image (LINK_arm_uart), the bridge and make qemu-robot.
include firmware/arm/qemu.mk

# $(call ARM_PROGRAMS,MAP,STORE)
ARM_PROGRAMS = arm_images arm_uart $(if $(filter $(VEC_MAP_$(2)),$(1)),arm_vectors)
# build/arm/<map>, build/arm-q16/<map>: the Cortex-M4 core, 32- and 16-bit Q; ROM from build/maps/<map>.
$(foreach m,$(ALL_MAPS),$(eval $(call VARIANT,build/arm/$(m),build/maps/$(m),arm,-DAPQ_Q_BITS=32,$(call ARM_PROGRAMS,$(m),dense))))
$(foreach m,$(ALL_MAPS),$(eval $(call VARIANT,build/arm-q16/$(m),build/maps/$(m),arm,-DAPQ_Q_BITS=16,$(call ARM_PROGRAMS,$(m),dense))))
# build/arm-sparse[-q16][-s<N>]/<map>: the same with the sparse Q store (firmware/qstore.mk:
# SPARSE_DEFS_, SPARSE_ARM_SLOTS); the default capacity, and APQ_SLOTS when given.
$(foreach q,32 16,$(foreach n,$(SPARSE_ARM_SLOTS),$(foreach m,$(ALL_MAPS),$(eval $(call VARIANT,\
  build/arm-sparse$(call SPARSE_SFX_,$(q),$(n))/$(m),build/maps/$(m),arm,$(call SPARSE_DEFS_,$(q),$(n)),$(call ARM_PROGRAMS,$(m),sparse))))))

batch-q16: deps map-notes $(patsubst %,build/maps-q16/%/apq_batch,$(MAPS)) ## build the 16-bit-Q batch runners build/maps-q16/<map>/apq_batch

# ---- host tools: vectors and stack analysis of the host core --------------------
# $(call HOST_LIB,QBITS,MAP,STORE): the host core of a map, Q width and store.
HOST_LIB = build/maps$(if $(filter sparse,$(3)),-sparse)$(if $(filter 16,$(1)),-q16)/$(2)/libapq_core.a
# $(call HOST_DEFS,QBITS,STORE): its defines; $(call ARM_HOST_DIR,QBITS,STORE): the tools' directory.
HOST_DEFS = $(if $(filter sparse,$(2)),$(call SPARSE_DEFS,$(1),),-DAPQ_Q_BITS=$(1))
ARM_HOST_DIR = build/arm-host/$(if $(filter sparse,$(2)),sparse-)q$(1)

# The vector generator and runner of a Q width and store, for its VEC_MAP_<store>.
define HOST_ARM_TOOLS
$(call ARM_HOST_DIR,$(1),$(2))/obj/%.o: firmware/arm/%.c build/.cflags | build/maps/$(VEC_MAP_$(2))/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $(call HOST_DEFS,$(1),$(2)) -Ifirmware -Ifirmware/arm -Ibuild/maps/$(VEC_MAP_$(2)) -I$(call vec_dir,$(1),$(2)) $$(DEPFLAGS) -c $$< -o $$@

$(call ARM_HOST_DIR,$(1),$(2))/obj/vecgen.o: tools/vecgen.c build/.cflags | build/maps/$(VEC_MAP_$(2))/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $(call HOST_DEFS,$(1),$(2)) $$(LAYER_INC_tools) -Ibuild/maps/$(VEC_MAP_$(2)) $$(DEPFLAGS) -c $$< -o $$@

$(call ARM_HOST_DIR,$(1),$(2))/obj/sim_drive.o: sim/sim_drive.c build/.cflags | build/maps/$(VEC_MAP_$(2))/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $(call HOST_DEFS,$(1),$(2)) $$(LAYER_INC_sim) -Ibuild/maps/$(VEC_MAP_$(2)) $$(DEPFLAGS) -c $$< -o $$@

$(call ARM_HOST_DIR,$(1),$(2))/apq_vecgen: $(call ARM_HOST_DIR,$(1),$(2))/obj/vecgen.o $(call ARM_HOST_DIR,$(1),$(2))/obj/sim_drive.o $(call HOST_LIB,$(1),$(VEC_MAP_$(2)),$(2)) $$(SIM_CORE_OBJ) build/obj/proc/proc_params.o build/obj/proc/proc_util.o
	$$(CC) $$(CFLAGS) $$^ $$(CCD_LIBS) -lm -o $$@

$(call ARM_HOST_DIR,$(1),$(2))/apq_vecrun: $(patsubst %,$(call ARM_HOST_DIR,$(1),$(2))/obj/%.o,vec_main_host vec_run vec_data) $(call HOST_LIB,$(1),$(VEC_MAP_$(2)),$(2))
	$$(CC) $$(CFLAGS) $$^ -o $$@
endef
$(foreach s,dense sparse,$(foreach q,32 16,$(eval $(call HOST_ARM_TOOLS,$(q),$(s)))))

# The host core again with the stack-usage flags, for make size only: $(1) map, $(2) Q bits, $(3) store.
# Never with the sanitizers (SANITIZE=1): their redzones would be measured as
# the firmware's frames and its globals' sizes, and the 512-byte frame check fail.
SU_CFLAGS = $(filter-out $(SAN_FLAGS),$(CFLAGS))
define HOST_SU_RULES
$(call ARM_HOST_DIR,$(2),$(3))/$(1)/su/%.o: firmware/%.c build/.cflags | build/maps/$(1)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(SU_CFLAGS) $$(CORE_FLAGS) $(SU_FLAGS) $(call HOST_DEFS,$(2),$(3)) -Ifirmware -Ibuild/maps/$(1) $$(DEPFLAGS) -c $$< -o $$@

$(call ARM_HOST_DIR,$(2),$(3))/$(1)/su/sizes.o: firmware/arm/sizes.c build/.cflags | build/maps/$(1)/apq_map_config.h
	@mkdir -p $$(@D)
	$$(CC) $$(SU_CFLAGS) -fno-common $(call HOST_DEFS,$(2),$(3)) -Ifirmware -Ibuild/maps/$(1) $$(DEPFLAGS) -c $$< -o $$@

endef
$(foreach s,dense sparse,$(foreach q,32 16,$(foreach m,$(ALL_MAPS),$(eval $(call HOST_SU_RULES,$(m),$(q),$(s))))))

# ---- targets ------------------------------------------------------------------
# Of QSTORE and QBITS (APQ_SLOTS: firmware/qstore.mk).
ARM_QDIR := $(ARM_STORE_DIR)
# The maps the all-maps targets build: dense, those within HOST_RAM_BUDGET;
# sparse, every map in maps/ (its agent is the same few KiB on any map).
ARM_MAPS_dense   = $(MAPS)
# (and, sparse, two maps of 3 and 4 robots from maps/multi/: the N-robot learner's value store)
MULTI_SIZE_MAPS := $(filter cross3_9x9 swap4_16x16,$(MAPS_MULTI))
ARM_MAPS_sparse  = $(SPARSE_MAPS) $(MULTI_SIZE_MAPS)
ARM_MAPS        := $(ARM_MAPS_$(QSTORE))
# The linked robot images shown: dense, VEC_MAP's (5x5) as the example;
# sparse, the large maps no dense robot fits.
ARM_IMAGE_MAPS_dense  = $(VEC_MAP_dense)
ARM_IMAGE_MAPS_sparse = 23x23 31x31 63x63 $(MULTI_SIZE_MAPS)
ARM_IMAGES := $(patsubst %,$(ARM_QDIR)/%/apq_robot.elf,$(filter $(ARM_IMAGE_MAPS_$(QSTORE)),$(ARM_MAPS)))

firmware-arm: deps map-notes arm-toolchain $(patsubst %,$(ARM_QDIR)/%/libapq_core.a,$(ARM_MAPS)) $(ARM_IMAGES) $(patsubst %,$(ARM_QDIR)/%/fit-$(ARM_PART).txt,$(ARM_MAPS)) ## build the core of every map for a Cortex-M4 (QBITS=32|16, QSTORE=dense|sparse), its link for the STM32F407VG and example images
	@$(foreach i,$(ARM_IMAGES),echo "$(i):"; $(ARM_SIZE) $(i);)
	@for m in $(ARM_MAPS); do echo "$$m: image for $(ARM_PART): $$(cat $(ARM_QDIR)/$$m/fit-$(ARM_PART).txt)"; done

# What make size reads, per map: the ARM cores, sizes.o (the agent's parts for
# nm -S, never linked), the image objects and link attempts; the host cores
# and their stack-usage objects. The sparse store: the default capacity.
SIZE_ARM_DIRS_dense  = build/arm/$(1) build/arm-q16/$(1)
SIZE_ARM_DIRS_sparse = build/arm-sparse/$(1) build/arm-sparse-q16/$(1)
SIZE_INPUTS = $(foreach m,$(ARM_MAPS),$(foreach d,$(call SIZE_ARM_DIRS_$(QSTORE),$(m)),$(d)/libapq_core.a \
    $(patsubst %,$(d)/obj/%.o,sizes robot_main_arm robot_fw startup port_stub) $(patsubst %,$(d)/fit-%.txt,$(ARM_FIT_LDS))) \
  $(foreach q,32 16,$(patsubst %,$(call ARM_HOST_DIR,$(q),$(QSTORE))/$(m)/su/%.o,apq apq_multi apq_link rng sizes) \
    $(call HOST_LIB,$(q),$(m),$(QSTORE))))

# The serial image of the store's vector map: the signing code's flash, RAM and stack.
SIZE_UART_IMAGE = $(ARM_QDIR)/$(VEC_MAP)/apq_robot_uart.elf
size: deps map-notes arm-toolchain $(SIZE_INPUTS) $(SIZE_UART_IMAGE) ## print flash, RAM and worst-case stack of the core of every map: host and ARM, Q 32 and 16 bits (QSTORE=dense|sparse), and the signing code's in the serial image
	@python3 firmware/arm/size_report.py --store $(QSTORE) --maps "$(ARM_MAPS)" --part $(ARM_PART) --fit "$(ARM_FIT_LDS)" \
	  --stack-reserve $(ARM_STACK) --entries "$(CORE_ENTRY)" --arm-prefix $(ARM_PREFIX) --uart-image $(SIZE_UART_IMAGE)

VEC_HOST_DIR := $(call ARM_HOST_DIR,$(QBITS),$(QSTORE))
VEC_DIR := $(call vec_dir,$(QBITS),$(QSTORE))
vectors: deps $(VEC_HOST_DIR)/apq_vecgen ## regenerate the vectors of QSTORE and QBITS (tests/vectors/[sparse-]q<B>/) from the host build (after a deliberate change of the core)
	@mkdir -p $(VEC_DIR)
	$(VEC_HOST_DIR)/apq_vecgen maps/$(VEC_MAP).map $(VEC_DIR)

# The vector image of the store's default capacity.
VEC_ARM_DIR := $(if $(filter sparse,$(QSTORE)),build/arm-sparse$(call SPARSE_SFX,$(QBITS),),$(call ARM_DIR,$(QBITS)))
test-firmware-arm: deps arm-toolchain qemu-arm-tool $(VEC_HOST_DIR)/apq_vecrun $(VEC_ARM_DIR)/$(VEC_MAP)/apq_vectors.elf ## replay the core's vectors (QSTORE, QBITS) on the host and on the Cortex-M4 under QEMU
	$(VEC_HOST_DIR)/apq_vecrun
	timeout 120 $(QEMU_ARM) $(QEMU_ARGS) -kernel $(VEC_ARM_DIR)/$(VEC_MAP)/apq_vectors.elf

# The signing benchmark image (make bench, bench/sig_bench.sh): the instructions
# of signing and verifying a serial message on the Cortex-M4, under QEMU -icount.
SIG_BENCH_DIR := build/arm/$(VEC_MAP_dense)
SIG_BENCH_ELF := $(SIG_BENCH_DIR)/apq_sig_bench.elf
$(SIG_BENCH_ELF): $(patsubst %,$(SIG_BENCH_DIR)/obj/%.o,startup sig_bench_arm semihost apq_wire apq_sig apq_blake2s) firmware/arm/$(ARM_PART).ld
	$(ARM_CC) $(ARM_LDFLAGS) -T$(ARM_PART).ld $(filter %.o,$^) -o $@
	$(call forbid_heap_and_float,arm,$@)

compare-qbits: build batch-q16 ## learning with 16- vs 32-bit Q tables: both maps, both inits, SEEDS (default 1-10)
	@bash firmware/arm/compare_qbits.sh "$(or $(SEEDS),1-10)" "$(TRIALS)" "$(MAPS)"
