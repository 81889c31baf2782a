# host_tools/paper.mk - `make paper`: the experiments of the paper's section V
# with several seeds, written to docs/RESULTS.md and docs/figures/.
# Included by the top-level Makefile. The experiments themselves (maps,
# seeds, trial counts, parameters) are listed in
# host_tools/apq_tools/paper/experiments.py; the runs go to $(PAPER_WORK)/runs/.
#
#   make paper            every experiment, fresh, then the report (~10 min on 2 cores)
#   make paper-report     the report again from the runs already in $(PAPER_WORK)
#   make paper-quick      the same pipeline with tiny runs, into build/paper-quick/ (not docs/)
#   make paper-robots     only section 8 ("More robots", ~5 min): its runs, then its part of docs/RESULTS.md
#                         and its figure rewritten; the other sections' text and numbers stay as they are
#   make paper-maps       regenerate maps/<N>x<N>.map and maps/mistime_*.map (committed inputs)

PAPER_WORK ?= build/paper
PAPER_JOBS ?= $(shell nproc 2>/dev/null || echo 2)
PAPER_PY    = PYTHONPATH=host_tools $(PY) -m apq_tools.paper
# The cells run on Dask (host_tools/apq_tools/cluster.py): in-process on this machine's cores, or on the
# cluster of DASK_SCHEDULER=tcp://host:8786. make paper reruns every cell; PAPER_RESUME=1 keeps the finished
# cells whose cache key (command, binary, map) is unchanged: an interrupted make paper goes on from there.
PAPER_RESUME ?= 0
PAPER_FRESH  = $(if $(filter 1,$(PAPER_RESUME)),,--fresh)

.PHONY: paper paper-report paper-quick paper-maps paper-robots

paper: build ## run every experiment of the paper (several seeds) and write docs/RESULTS.md, docs/figures/
	$(PAPER_PY) run --plan full --work $(PAPER_WORK) --docs docs --jobs $(PAPER_JOBS) $(PAPER_FRESH)

paper-report: deps ## rewrite docs/RESULTS.md and docs/figures/ from the runs make paper left in build/paper
	$(PAPER_PY) report --plan full --work $(PAPER_WORK) --docs docs

paper-quick: build ## make paper with tiny runs (pipeline check), into build/paper-quick/
	$(PAPER_PY) run --plan quick --work build/paper-quick --docs build/paper-quick/docs --jobs $(PAPER_JOBS) $(PAPER_FRESH)

paper-robots: build ## run only section 8 of make paper ("More robots") and rewrite only its part of docs/RESULTS.md
	$(PAPER_PY) run --plan full --section robots --work $(PAPER_WORK) --docs docs --jobs $(PAPER_JOBS) $(PAPER_FRESH)

paper-maps: deps ## regenerate the scale and mistiming maps in maps/ (then make build)
	$(PAPER_PY) maps

# ---- batch runners with another ROM (gamma, success) for the sensitivity runs -----
# build/paper/rom/g<GAMMA>-s<SUCCESS>/<map>/: the build/maps/<map>/ variant
# with a ROM of its own (the heuristic and APQ_GAMMA_Q16 differ) and its
# batch runner. Any gamma and success may be asked for, so the rules exist for
# the variants named on the command line: the paper tool runs
# make build/paper/rom/g0.99-s0.9/5x5/apq_batch.
paper_words = $(subst /, ,$(1))
paper_tag   = $(word 4,$(call paper_words,$(1)))
paper_map   = $(word 5,$(call paper_words,$(1)))
paper_gamma = $(patsubst g%,%,$(word 1,$(subst -, ,$(call paper_tag,$(1)))))
paper_succ  = $(patsubst s%,%,$(word 2,$(subst -, ,$(call paper_tag,$(1)))))
PAPER_ROM_DIRS := $(sort $(foreach g,$(filter build/paper/rom/%,$(MAKECMDGOALS)),\
  build/paper/rom/$(call paper_tag,$(g))/$(call paper_map,$(g))))

define PAPER_ROM_VARIANT
$(if $(and $(call paper_gamma,$(1)),$(call paper_succ,$(1)),\
  $(filter g$(call paper_gamma,$(1))-s$(call paper_succ,$(1)),$(call paper_tag,$(1)))),,\
  $(error $(1): a paper ROM variant is build/paper/rom/g<GAMMA>-s<SUCCESS>/<map>/))
$(if $(map_file.$(call paper_map,$(1))),,$(error $(1): no map $(call paper_map,$(1)) in maps/))
$(eval $(call ROM,$(1),$(call paper_map,$(1)),$(call paper_gamma,$(1)),$(call paper_succ,$(1)),$(REWARD_STEP)))
$(eval $(call VARIANT,$(1),$(1),host,,apq_batch))
endef
$(foreach d,$(PAPER_ROM_DIRS),$(call PAPER_ROM_VARIANT,$(d)))
