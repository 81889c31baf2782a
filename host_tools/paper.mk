# host_tools/paper.mk - `make paper`: the experiments of the paper's section V
# with several seeds, written to docs/RESULTS.md and docs/figures/.
# Included by the top-level Makefile. The experiments themselves (maps,
# seeds, trial counts, parameters) are listed in
# host_tools/apq_tools/paper/experiments.py; the runs go to $(PAPER_WORK)/runs/.
#
#   make paper            every experiment, fresh, then the report (~10 min on 2 cores)
#   make paper-report     the report again from the runs already in $(PAPER_WORK)
#   make paper-quick      the same pipeline with tiny runs, into build/paper-quick/ (not docs/)
#   make paper-maps       regenerate maps/<N>x<N>.map and maps/mistime_*.map (committed inputs)

PAPER_WORK ?= build/paper
PAPER_JOBS ?= $(shell nproc 2>/dev/null || echo 2)
PAPER_PY    = PYTHONPATH=host_tools $(PY) -m apq_tools.paper

.PHONY: paper paper-report paper-quick paper-maps

paper: build ## run every experiment of the paper (several seeds) and write docs/RESULTS.md, docs/figures/
	$(PAPER_PY) run --plan full --work $(PAPER_WORK) --docs docs --jobs $(PAPER_JOBS)

paper-report: deps ## rewrite docs/RESULTS.md and docs/figures/ from the runs make paper left in build/paper
	$(PAPER_PY) report --plan full --work $(PAPER_WORK) --docs docs

paper-quick: build ## make paper with tiny runs (pipeline check), into build/paper-quick/
	$(PAPER_PY) run --plan quick --work build/paper-quick --docs build/paper-quick/docs --jobs $(PAPER_JOBS)

paper-maps: deps ## regenerate the scale and mistiming maps in maps/ (then make build)
	$(PAPER_PY) maps

# ---- batch runners with another ROM (gamma, success) for the sensitivity runs -----
# build/paper/rom/g<GAMMA>-s<SUCCESS>/<map>/apq_batch: the same sources as
# build/maps/<map>/apq_batch, only the ROM heuristic and APQ_GAMMA_Q16 differ.
# Built on demand by the paper tool (make build/paper/rom/g0.99-s0.9/5x5/apq_batch).
paper_tag   = $(firstword $(subst /, ,$(1)))
paper_gamma = $(patsubst g%,%,$(word 1,$(subst -, ,$(call paper_tag,$(1)))))
paper_succ  = $(patsubst s%,%,$(word 2,$(subst -, ,$(call paper_tag,$(1)))))
paper_map   = $(lastword $(subst /, ,$(1)))

build/paper/rom/%/apq_map_config.h build/paper/rom/%/apq_rom.c: build/bin/apq_romgen $(wildcard maps/*.map)
	@mkdir -p build/paper/rom/$*
	build/bin/apq_romgen --map maps/$(call paper_map,$*).map --out build/paper/rom/$* \
	  --gamma $(call paper_gamma,$*) --success $(call paper_succ,$*) --reward-step $(REWARD_STEP)

build/paper/rom/%/obj/apq.o: firmware/apq.c $(wildcard firmware/*.h) build/paper/rom/%/apq_map_config.h build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(CORE_FLAGS) -Ifirmware -Ibuild/paper/rom/$* -c $< -o $@

build/paper/rom/%/obj/apq_link.o: firmware/apq_link.c $(wildcard firmware/*.h) build/paper/rom/%/apq_map_config.h build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(CORE_FLAGS) -Ifirmware -Ibuild/paper/rom/$* -c $< -o $@

build/paper/rom/%/obj/apq_rom.o: build/paper/rom/%/apq_rom.c build/paper/rom/%/apq_map_config.h build/.cflags
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(CORE_FLAGS) -Ifirmware -Ibuild/paper/rom/$* -c $< -o $@

define PAPER_SIM_AGENT_RULE
build/paper/rom/%/obj/$(1).o: sim/$(1).c $$(wildcard firmware/*.h sim/*.h) build/paper/rom/%/apq_map_config.h build/.cflags
	@mkdir -p $$(@D)
	$$(CC) $$(CFLAGS) $$(INC) -Ibuild/paper/rom/$$* -c $$< -o $$@
endef
$(foreach s,$(SIM_AGENT),$(eval $(call PAPER_SIM_AGENT_RULE,$(s))))

build/paper/rom/%/apq_batch: $(foreach s,$(SIM_AGENT),build/paper/rom/%/obj/$(s).o) build/obj/sim/batch_pool.o build/paper/rom/%/obj/apq.o build/paper/rom/%/obj/apq_link.o build/paper/rom/%/obj/apq_rom.o build/obj/firmware/rng.o build/obj/host/proc_params.o build/obj/host/proc_util.o $(SIM_CORE_OBJ)
	$(CC) $(CFLAGS) $^ $(CCD_LIBS) -lm -o $@
