# firmware/arm/qemu.mk - the robot image on a serial line, in a live LCM run.
# Included by firmware/arm/arm.mk. firmware/README.md ("The image in the
# loop") explains the pieces:
#
#   build/arm/<map>/apq_robot_uart.elf   the robot image with the USART1 driver
#                                        and COBS/CRC-16 framing (in every ARM
#                                        variant: arm-q16/, arm-sparse/, ...)
#   build/bin/apq_bridge                 host process: LCM robot <-> serial line
#                                        (QEMU's chardev or a board's tty)
#   build/tests/test_frame               CMocka tests of the framing and codec
#
#   make qemu-robot [MAP=5x5]            build both (and install QEMU if missing)
#   make sim-run ROBOT1=qemu             robot 1 is the image under QEMU (ROBOT0, and on a
#                                        map of 3 or 4 robots ROBOT2, ROBOT3, too)
#   make sim-run ROBOT1='cmd:python my_robot.py'
#                                        robot 1 is your program (any k too)
#   make qemu-robot MAP=23x23 QSTORE=sparse, make sim-run MAP=23x23 ROBOT1=qemu QSTORE=sparse:
#                                        the same with the sparse store (build/arm-sparse/<map>/)
#   make sim-run ... ROBOT_TIMEOUT=S     the simulator's silent-robot timeout (sim-run's default:
#                                        5 s, 30 s with a QEMU robot)

# ROBOTk for robot k = 0..3 (APQ_MAX_ROBOTS); sim-run refuses qemu for a robot the map does not have.
# ROBOTk='cmd:PROGRAM ARGS...' runs a program of your own as robot k (lcmtypes/README.md, "Any program as
# a robot"): the value goes to sim-run as one word, which splits it (shlex) and runs it without a shell.
ROBOT_VARS := ROBOT0 ROBOT1 ROBOT2 ROBOT3
ROBOT0 ?= host
ROBOT1 ?= host
ROBOT2 ?= host
ROBOT3 ?= host
robot_kind = $(if $(filter cmd:%,$(firstword $(1))),cmd,$(1))
$(foreach r,$(ROBOT_VARS),$(if $(filter-out host qemu cmd,$(call robot_kind,$($(r)))),\
  $(error $(r) must be host, qemu or cmd:PROGRAM ARGS..., not '$($(r))')))
QEMU_ROBOTS := $(filter qemu,$(foreach r,$(ROBOT_VARS),$(call robot_kind,$($(r)))))
# One shell word: the value in single quotes, each ' in it as '\''.
shell_word = '$(subst ','\'',$(1))'
RUN_ARGS += --robot0 $(call shell_word,$(ROBOT0)) --robot1 $(call shell_word,$(ROBOT1)) --robot2 $(call shell_word,$(ROBOT2)) --robot3 $(call shell_word,$(ROBOT3))
RUN_ARGS += $(if $(ROBOT_TIMEOUT),--robot-timeout $(ROBOT_TIMEOUT))

# ---- host side: the codec and the bridge ------------------------------------
FRAME_CORE := apq_frame apq_wire
FRAME_HOST_OBJ := $(patsubst %,build/obj/firmware/%.o,$(FRAME_CORE))

# Like the agent, the codec may not touch floating point (-mgeneral-regs-only).
build/obj/firmware/apq_frame.o build/obj/firmware/apq_wire.o: build/obj/firmware/%.o: firmware/%.c build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(CORE_FLAGS) -Ifirmware $(DEPFLAGS) -c $< -o $@

# The bridge joins the run with the host robot's LCM half (ROBOT_HOST_OBJ: robot_lcm.o);
# the codec signs with SIG_OBJ (the Makefile's), unless the LCM half links it already.
build/bin/apq_bridge: build/obj/host/bridge_main.o $(FRAME_HOST_OBJ) $(filter-out $(ROBOT_HOST_OBJ),$(SIG_OBJ)) build/obj/firmware/rng.o $(ROBOT_HOST_OBJ) $(LCM_C_OBJ)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $^ $(LCM_LIBS) -lm -o $@

build: build/bin/apq_bridge

# The unit test links the codec too (tests/tests.mk's pattern rule does not).
build/tests/test_frame: tests/unit/test_frame.c $(FRAME_HOST_OBJ) $(SIG_OBJ) build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -Wno-unused-parameter -Ifirmware -Itests/unit $(DEPFLAGS) $< $(FRAME_HOST_OBJ) $(SIG_OBJ) -lcmocka -o $@

# ---- the serial robot image --------------------------------------------------
# A program of every ARM variant (arm.mk's ARM_PROGRAMS; the VARIANT macro in
# the top Makefile): $(1) DIR, $(2) ROMDIR, $(3) DEFINES. So each core has its
# serial image beside its other images, dense or sparse, 32- or 16-bit Q:
# build/arm[-sparse][-q16][-s<N>]/<map>/apq_robot_uart.elf. Its objects come
# from the variant's pattern rules ($(1)/obj/%.o): the robot loop robot_fw.o
# from firmware/, as the host robot's, its entry and port from firmware/arm/.
# apq_sig and apq_blake2s: the image signs and verifies its frames (make size gives their flash).
UART_IMAGE_OBJ := startup robot_main_arm robot_fw port_uart uart_stm32 apq_frame apq_wire apq_sig apq_blake2s
define LINK_arm_uart
$(1)/apq_robot_uart.elf: $(patsubst %,$(1)/obj/%.o,$(UART_IMAGE_OBJ)) $(1)/libapq_core.a firmware/arm/$(ARM_PART).ld firmware/arm/apq_sections.ld
	$$(ARM_CC) $$(ARM_LDFLAGS) -T$(ARM_PART).ld -Wl,-Map=$$@.map $$(filter %.o %.a,$$^) -o $$@
	$$(call forbid_heap_and_float,arm,$$@)

endef

.PHONY: qemu-robot qemu-robot-if-possible
# The image of QSTORE and QBITS (and APQ_SLOTS): a 23x23 or larger robot fits
# the part only with the sparse store (make qemu-robot MAP=23x23 QSTORE=sparse).
QEMU_QDIR = $(ARM_STORE_DIR)
qemu-robot: deps arm-toolchain qemu-arm-tool build/bin/apq_bridge $(QEMU_QDIR)/$(MAP_NAME)/apq_robot_uart.elf ## build the serial robot image for MAP (QSTORE, QBITS) and the bridge (make sim-run ROBOT1=qemu)
	@$(ARM_SIZE) $(QEMU_QDIR)/$(MAP_NAME)/apq_robot_uart.elf

# sim-run with a QEMU robot needs the image, the bridge and QEMU.
ifneq ($(QEMU_ROBOTS),)
sim-run: qemu-robot
endif

# make bench measures a run with a QEMU robot when one can be built.
bench: qemu-robot-if-possible
qemu-robot-if-possible:
	@$(MAKE) -s qemu-robot MAP=$(VEC_MAP_dense) QBITS=32 QSTORE=dense >/dev/null 2>&1 || echo "bench: no QEMU robot (make qemu-robot failed); its line will be skipped"
