# tests/tests.mk - unit (CMocka), integration (real processes over LCM) and
# host-tool (pytest) tests. Included by the top-level Makefile.
#
# Unit tests: every tests/unit/test_<module>.c is one CMocka binary
# build/tests/test_<module>, linked against all the cores. Firmware code is
# compiled for the 5x5 map (build/maps/5x5), the tests' reference build.

UNIT_SRC  := $(wildcard tests/unit/test_*.c)
UNIT_BINS := $(patsubst tests/unit/%.c,build/tests/%,$(UNIT_SRC))
TEST_MAP  := 5x5
TEST_LIBS_OBJ = $(SIM_CORE_OBJ) $(SIM_LOCKSTEP_OBJ) build/obj/sim/sim_env.o build/maps/$(TEST_MAP)/obj/sim_drive.o \
  build/obj/proc/proc_params.o build/obj/proc/proc_util.o build/obj/proc/proc_key.o $(SIG_OBJ) \
  build/maps/$(TEST_MAP)/libapq_core.a $(LCM_C_OBJ)

# One source each, compiled and linked in one step: its headers go to build/tests/test_<module>.d.
build/tests/test_%: tests/unit/test_%.c $(TEST_LIBS_OBJ) build/.cflags | build/lcmtypes/.stamp
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -Wno-unused-parameter $(INC_ALL) -Itests/unit -Ibuild/maps/$(TEST_MAP) $(LCM_CFLAGS) $(CCD_CFLAGS) \
	  $(DEPFLAGS) $< $(TEST_LIBS_OBJ) -lcmocka $(CCD_LIBS) $(LCM_LIBS) -lm -o $@

# test_msgs decodes garbage: LCM's string decoder mallocs the length it read
# (up to 2 GB) before it checks it against the buffer, and under ASan each such
# allocation maps and poisons its shadow (minutes of the sanitizer pass). With
# a 16 MB cap ASan fails them at once (allocator_may_return_null: NULL, which
# the decoder never writes to: the bounds check fails first), as a small
# target's malloc would. Only there: other tests may allocate more.
UNIT_ENV_test_msgs := ASAN_OPTIONS="$$ASAN_OPTIONS:max_allocation_size_mb=16"
# ASan's warning for each allocation so refused (thousands): counted, not printed.
ASAN_REFUSED := AddressSanitizer failed to allocate
test-unit: build $(UNIT_BINS) ## run the CMocka unit tests
	@fail=0; for t in $(UNIT_BINS); do echo "== $$t"; \
	  case $$t in */test_msgs) env $(UNIT_ENV_test_msgs) APQ_REPO=$(CURDIR) $$t 2> $$t.stderr || fail=1; \
	      grep -v "$(ASAN_REFUSED)" $$t.stderr >&2; n=$$(grep -c "$(ASAN_REFUSED)" $$t.stderr); \
	      [ $$n = 0 ] || echo "   ($$n allocations refused under the 16 MB cap, as meant; ASan's lines in $$t.stderr)";; \
	    *) APQ_REPO=$(CURDIR) $$t || fail=1;; esac; done; \
	  if [ $$fail != 0 ]; then echo "unit tests FAILED" >&2; exit 1; fi

# The sanitizer pass (SANITIZE=1) leaves out the pytest tests marked
# sanitize_skip: repeats of C paths other tests of the pass run, or no C of
# ours at all (tests/conftest.py; each mark says why). The plain pass runs all.
PYTEST_PASS := $(if $(filter 1,$(SANITIZE)),-m "not sanitize_skip")

test-integration: build ## run the multi-process LCM tests (pytest; SANITIZE=1: not those marked sanitize_skip)
	PYTHONPATH=host_tools $(PY) -m pytest -q $(PYTEST_PASS) tests/integration

# The host's C conversions and hash on stdin, for tests/python/test_facts.py
# (it compares the Python ones with them).
build/tests/facts_probe: tests/python/facts_probe.c $(SIG_OBJ) build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -Ifirmware $(DEPFLAGS) $< $(SIG_OBJ) -o $@

test-python: build build/tests/facts_probe ## run the host-tool tests (pytest; SANITIZE=1: not those marked sanitize_skip)
	PYTHONPATH=host_tools $(PY) -m pytest -q $(PYTEST_PASS) tests/python

test: test-unit test-fuzz-regressions test-integration test-python ## install what is needed, build, and run every test
