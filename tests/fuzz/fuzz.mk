# tests/fuzz/fuzz.mk - coverage-guided fuzzing of every parser of outside
# input (map files, LCM messages, checkpoints and journals) with libFuzzer,
# and the replay of seeds and found crashes as regression tests.
#
#   make fuzz [FUZZ_SECONDS=60]   fuzz each target for FUZZ_SECONDS (clang, ASan, UBSan);
#                                 crashes land in tests/fuzz/regressions/<target>/: fix the
#                                 bug, rename the input regress-<what>, commit it
#   make test-fuzz-regressions    replay seeds + regressions with the normal compiler (part of make test)

FUZZ_TARGETS := map msgs checkpoint
FUZZ_SECONDS ?= 30
CLANG        ?= clang
FUZZ_FLAGS   := -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
FUZZ_SRC_map        = sim/sim_map.c
FUZZ_SRC_msgs       = $(LCM_C_SRC)
FUZZ_SRC_checkpoint = firmware/host/robot_store.c firmware/apq.c firmware/apq_common.c firmware/apq_link.c firmware/rng.c \
                      build/maps/5x5/apq_rom.c
FUZZ_INC := $(INC_ALL) -Ibuild/maps/5x5 $(LCM_CFLAGS)

.PHONY: fuzz test-fuzz-regressions clang-deps

clang-deps: ## install clang and libFuzzer if missing (as root; for make fuzz)
	@command -v $(CLANG) >/dev/null && test -n "$$(ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a 2>/dev/null)" || { \
	  echo "installing clang and libFuzzer (clang, libclang-rt-14-dev)"; \
	  $(call apt_install,clang libclang-rt-14-dev); }

# Each source is one object, so each has its dependency file: the libFuzzer
# builds (clang, instrumented) in build/fuzz/obj/, the regression runners
# (the normal compiler) in build/tests/obj/fuzz/, both named after the
# source's path (sim/sim_map.c -> .../sim/sim_map.o).
fuzz_objs = $(patsubst %.c,$(1)/%.o,tests/fuzz/fuzz_$(2).c $(FUZZ_SRC_$(2)))
FUZZ_PRE := build/lcmtypes/.stamp build/maps/5x5/apq_map_config.h

build/fuzz/obj/%.o: %.c | clang-deps $(FUZZ_PRE)
	@mkdir -p $(@D)
	$(CLANG) $(FUZZ_FLAGS) $(FUZZ_INC) $(DEPFLAGS) -c $< -o $@

build/tests/obj/fuzz/%.o: %.c build/.cflags | $(FUZZ_PRE)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -Wno-unused-parameter $(FUZZ_INC) $(DEPFLAGS) -c $< -o $@

# $(1): a target of FUZZ_TARGETS.
define FUZZ_RULES
build/fuzz/fuzz_$(1): $(call fuzz_objs,build/fuzz/obj,$(1)) | clang-deps
	$$(CLANG) $$(FUZZ_FLAGS) $$^ $$(LCM_LIBS) -o $$@

build/tests/fuzz_regress_$(1): build/tests/obj/fuzz/tests/fuzz/regress_main.o $(call fuzz_objs,build/tests/obj/fuzz,$(1))
	$$(CC) $$(CFLAGS) $$^ $$(LCM_LIBS) -o $$@
endef
$(foreach t,$(FUZZ_TARGETS),$(eval $(call FUZZ_RULES,$(t))))

fuzz: build $(patsubst %,build/fuzz/fuzz_%,$(FUZZ_TARGETS)) ## fuzz the parsers for FUZZ_SECONDS each (libFuzzer)
	@set -e; for t in $(FUZZ_TARGETS); do \
	  mkdir -p build/fuzz/corpus/$$t tests/fuzz/regressions/$$t; \
	  echo "== fuzzing $$t for $(FUZZ_SECONDS) s"; \
	  build/fuzz/fuzz_$$t -max_total_time=$(FUZZ_SECONDS) -max_len=65536 -timeout=10 \
	    -artifact_prefix=tests/fuzz/regressions/$$t/ build/fuzz/corpus/$$t tests/fuzz/seeds/$$t \
	    2>&1 | grep -E '^(#[0-9]+ +DONE|==[0-9]+==ERROR|artifact_prefix|SUMMARY|Done)' || true; \
	done
	@new=$$(find tests/fuzz/regressions -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' -o -name 'oom-*' \)); \
	  if [ -n "$$new" ]; then echo "fuzzing found: $$new"; echo "fix the bug, rename each to regress-<what>, commit it"; exit 1; fi

test-fuzz-regressions: build $(patsubst %,build/tests/fuzz_regress_%,$(FUZZ_TARGETS)) ## replay fuzz seeds and found crashes
	@set -e; for t in $(FUZZ_TARGETS); do build/tests/fuzz_regress_$$t tests/fuzz/seeds/$$t tests/fuzz/regressions/$$t; done
