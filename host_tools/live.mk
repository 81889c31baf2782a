# host_tools/live.mk - looking at a running system from another terminal.
# Included by the top-level Makefile.
#
#   make spy      lcm-spy (LCM's Java traffic inspector) on SPY_URL, with our
#                 types decoded: lcm-gen -j, javac, a jar in build/java/
#   make watch    the live view: python -m apq_tools watch on WATCH_URL
#
# Both follow the run of `make sim-run` (PORT). A run has three buses
# (lcmtypes/README.md): the steps on PORT, the answers on PORT+1, the
# records on PORT+2. lcm-spy shows one bus, SPY_BUS (default records, so it
# is no passenger on the step traffic; step or answer to inspect those, at
# the run's cost); watch listens to the records bus of WATCH_URL, the run's
# URL. lcm-spy is a Swing window:
# it needs a display (a desktop, or ssh -X). The jar of our types alone is
# `make java-types`; a headless JDK is installed from Debian when javac is
# missing, as the Makefile installs its other Debian packages.

SPY_BUS    ?= records
SPY_PORT    = $(if $(filter step,$(SPY_BUS)),$(PORT),$(if $(filter answer,$(SPY_BUS)),$(shell echo $$(($(PORT) + 1))),$(shell echo $$(($(PORT) + 2)))))
SPY_URL    ?= udpm://239.255.76.67:$(SPY_PORT)?ttl=0
WATCH_URL  ?= udpm://239.255.76.67:$(PORT)?ttl=0
WATCH_ARGS ?=
JAVA_TYPES_JAR := build/java/apq_types.jar
LCM_JAR     = $(LCM_SITE)/share/java/lcm.jar
JDK_PACKAGE := openjdk-17-jdk-headless

.PHONY: spy watch java-types java-deps

java-deps:
	@if ! command -v javac >/dev/null || ! command -v jar >/dev/null; then \
	  echo "installing Debian package: $(JDK_PACKAGE) (javac and jar, for make spy)"; \
	  if [ "$$(id -u)" != 0 ]; then echo "error: need root (or sudo) for apt-get install $(JDK_PACKAGE)" >&2; exit 1; fi; \
	  $(call apt_install,$(JDK_PACKAGE)); \
	fi

# One class per LCM type (apq/<type>.class), compiled against the lcm.jar of
# the pinned wheel, so lcm-spy's class discovery finds them by fingerprint.
$(JAVA_TYPES_JAR): $(wildcard lcmtypes/*.lcm) | build/lcm.mk java-deps
	@rm -rf build/java && mkdir -p build/java/src build/java/classes
	$(VENV)/bin/lcm-gen -j --jpath build/java/src $(wildcard lcmtypes/*.lcm)
	javac -nowarn -encoding UTF-8 -cp $(LCM_JAR) -d build/java/classes $$(find build/java/src -name '*.java' | sort)
	jar cf $@ -C build/java/classes .

java-types: $(JAVA_TYPES_JAR) ## the Java classes of our LCM types in a jar, build/java/apq_types.jar

spy: $(JAVA_TYPES_JAR) ## lcm-spy with our types decoded, on one bus of the PORT run (SPY_BUS=records|step|answer, default records) or SPY_URL
	@case '$(SPY_BUS)' in records|step|answer) ;; *) echo "make spy: SPY_BUS is records, step or answer, not '$(SPY_BUS)'" >&2; exit 2;; esac
	@if [ -z "$$DISPLAY$$WAYLAND_DISPLAY" ]; then \
	  echo "make spy: lcm-spy is a window (Java Swing) and no display is set: run it on a desktop or over ssh -X" >&2; \
	  echo "          (the jar is $(JAVA_TYPES_JAR): CLASSPATH=$(abspath $(JAVA_TYPES_JAR)) lcm-spy --lcm-url=URL)" >&2; \
	  exit 1; fi
	CLASSPATH=$(abspath $(JAVA_TYPES_JAR)) $(LCM_SITE)/bin/lcm-spy --lcm-url='$(SPY_URL)'

watch: build/lcmtypes/.stamp ## live view of a running system: the records bus of WATCH_URL (WATCH_ARGS: --prefix P, --map FILE, --key FILE)
	PYTHONPATH=host_tools $(PY) -m apq_tools watch --lcm-url '$(WATCH_URL)' $(WATCH_ARGS)
