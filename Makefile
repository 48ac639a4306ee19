# `make reproduce` and `make test` each set up .venv when it is missing (quickly skipped when it is there),
# install tlsph with its test extras, then run the main job / the test suite.
SHELL := /bin/bash
PYTHON ?= $(shell command -v python3.11 || command -v python3.12 || command -v python3.13 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.tlsph-installed
PYTEST_ARGS ?=
# the fast suite's pytest-xdist workers: one per core of the CI machine (2); TEST_WORKERS=0 runs it in one process
TEST_WORKERS ?= 2

.PHONY: setup bytecode test test-slow test-all reproduce reproduce-quick reproduce-lpanel bench mutate chromium gmsh-libs clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "tlsph needs Python 3.11 or newer")'
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	@$(MAKE) --no-print-directory gmsh-libs
	@touch $(STAMP)

# The suite without the long physics runs (marked slow), in TEST_WORKERS processes; `make test-all` runs everything.
test: setup bytecode
	$(PY) -m pytest -m "not slow" -n $(TEST_WORKERS) $(PYTEST_ARGS)

# tlsph's bytecode, written once (0.4 s) for the hundreds of processes the suite starts: with PYTHONDONTWRITEBYTECODE
# set (as on this machine) each of them compiled the source of every module it imports again (0.1 s a command line)
bytecode: setup
	@$(PY) -m compileall -q src > /dev/null

# The long physics runs alone (3D damage bars, the 10 L/c_e stability run, a killed and resumed `reproduce --quick`),
# in one process: each run uses both cores (numba threads).
test-slow: setup bytecode
	$(PY) -m pytest -m slow $(PYTEST_ARGS)

test-all: setup bytecode
	$(PY) -m pytest $(PYTEST_ARGS)

reproduce: setup
	$(VENV)/bin/tlsph reproduce

reproduce-quick: setup
	$(VENV)/bin/tlsph reproduce --quick

# The L-shaped concrete panel study (issue 33): runs/lpanel/, its report runs/lpanel/report.md and .html; it
# resumes (run it again to finish what an interrupted call left); LPANEL_ARGS=--quick for its four coarsest runs.
LPANEL_ARGS ?=
reproduce-lpanel: setup
	$(VENV)/bin/tlsph reproduce lpanel --jobs 2 $(LPANEL_ARGS)

bench: setup
	$(VENV)/bin/tlsph bench

# Mutation testing with cosmic-ray (not in CI: about three hours on two cores). MUTATE_MODULES picks files, e.g.
# make mutate MUTATE_MODULES=src/tlsph/problem/measures.py; MUTATE_ARGS=--full (every mutant, no sample) or --retest (the
# last survivors against the current tests); reports in runs/mutate/.
MUTATE_MODULES ?=
MUTATE_ARGS ?=
mutate: setup
	$(PY) -m pip install --quiet -e '.[test,mutate]'
	PATH="$(CURDIR)/$(VENV)/bin:$$PATH" $(PY) scripts/mutate.py $(MUTATE_ARGS) $(MUTATE_MODULES)

# Chromium from the distribution's packages, for the browser test of the report page (tests/test_report_page.py,
# skipped without it outside CI); nothing to do when it is on PATH. apt-get needs root (or sudo).
chromium:
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || { \
	  SUDO=$$( [ "$$(id -u)" -eq 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; }

# The system libraries the gmsh wheel's libgmsh links (GLU and GL, X11 client libraries, fontconfig, OpenMP), from the
# distribution's packages, only when ldd finds one of them missing: nothing to do (and nothing printed) when all are
# there. apt-get needs root (or sudo); `import gmsh` is checked afterwards.
GMSH_PACKAGES := libglu1-mesa libgl1 libx11-6 libxrender1 libxcursor1 libxfixes3 libxext6 libxft2 libxinerama1 libxi6 \
  libsm6 libice6 libfontconfig1 libgomp1
gmsh-libs:
	@lib=$$(find $(VENV) -name 'libgmsh.so*' -print -quit 2>/dev/null); \
	if [ -z "$$lib" ]; then echo "gmsh-libs: no libgmsh.so in $(VENV): run make setup" >&2; exit 1; fi; \
	missing=$$(echo $$(ldd "$$lib" 2>/dev/null | awk '/not found/ {print $$1}')); \
	if [ -n "$$missing" ]; then \
	  echo "gmsh-libs: $$lib cannot find $$missing; installing $(GMSH_PACKAGES)"; \
	  SUDO=$$( [ "$$(id -u)" -eq 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(GMSH_PACKAGES); \
	  $(PY) -c 'import gmsh' || { echo "gmsh-libs: import gmsh still fails; missing: $$(ldd "$$lib" | awk '/not found/ {print $$1}')" >&2; exit 1; }; \
	fi

clean:
	rm -rf $(VENV) runs .pytest_cache
