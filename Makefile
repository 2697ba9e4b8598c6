# Two commands: `make paper` builds every result and the manuscript; `make test` runs the checks.
VENV    ?= .venv
PYTHON  := $(VENV)/bin/python
CORES   ?= 2
# Snakemake loads profiles/default by itself (the workflow profile beside the Snakefile); naming it
# again with --profile would load it twice.
SNAKE   := $(VENV)/bin/snakemake --cores $(CORES)

# The exact versions (with their hashes) that make the committed results and baselines.
LOCK    := requirements.lock
# What installs them: uv, or pip (`make INSTALLER=pip ...`, also where uv cannot be had).
INSTALLER ?= uv

.PHONY: paper test lint unit data bench clean lock

# Install the locked versions, then the project itself (editable, built with the locked
# setuptools: nothing unpinned is fetched). uv installs them, hashes checked, several times faster
# than pip; uv itself is the lock's own pin, installed with its hashes by the pip of the Python
# that makes the environment (`pip --python`), so the environment is made without a pip of its
# own: ensurepip's copy took 4.5 of the 6.9 s that making it and installing uv took (docs/speed.md);
# the lock brings its own pip. Where python3 has no pip, ensurepip gives the environment one to
# install uv with; where uv cannot be had (no wheel for the platform) or fails, that pip installs
# the lock instead.
$(VENV)/.installed: $(LOCK) pyproject.toml
	@echo "make: creating $(VENV) and installing $(LOCK) into it"
	python3 -m venv --without-pip $(VENV)
	@started=$$(date +%s); \
	awk '/^uv==/ {keep = 1; print; next} keep && /^ / {print; next} {keep = 0}' $(LOCK) \
	  > $(VENV)/uv-requirement.txt; \
	if [ "$(INSTALLER)" = uv ] \
	  && { python3 -m pip --python $(PYTHON) install --quiet --require-hashes \
	      -r $(VENV)/uv-requirement.txt 2>/dev/null \
	    || { $(PYTHON) -m ensurepip --default-pip >/dev/null \
	      && $(VENV)/bin/pip install --quiet --require-hashes -r $(VENV)/uv-requirement.txt; }; } \
	  && echo "make: installing the locked packages with uv" \
	  && UV_LINK_MODE=copy $(VENV)/bin/uv pip install --quiet --python $(PYTHON) \
	    --require-hashes -r $(LOCK) \
	  && UV_LINK_MODE=copy $(VENV)/bin/uv pip install --quiet --python $(PYTHON) \
	    --no-deps --no-build-isolation -e .; then :; \
	else \
	  echo "make: installing the locked packages with pip (a few minutes)"; \
	  $(PYTHON) -m ensurepip --default-pip >/dev/null || exit 1; \
	  $(VENV)/bin/pip install --quiet --require-hashes -r $(LOCK) \
	  && $(VENV)/bin/pip install --quiet --no-deps --no-build-isolation -e . || exit 1; \
	fi; \
	echo "make: environment ready in $$(( $$(date +%s) - started )) s"
	@touch $@

# Regenerate the lock from pyproject.toml's ranges after changing a dependency (pins that still
# fit are kept); `make lock LOCK_ARGS=--upgrade` moves every pin to the newest allowed version.
# Run it with Python 3.11, the version the lock is for.
lock: $(VENV)/.installed
	$(VENV)/bin/pip-compile --quiet --generate-hashes --allow-unsafe --strip-extras \
	  --no-emit-index-url --no-emit-find-links --extra workflow --extra cluster --extra dev \
	  $(LOCK_ARGS) --output-file $(LOCK) pyproject.toml

# One line per job (src/snakemake_logger_plugin_fakirplane); the full log is in .snakemake/log/.
# Python's bytecode cache on for the build, as on a default install (an empty value is unset):
# uv installs no bytecode, and where PYTHONDONTWRITEBYTECODE is set (as in many containers) every
# job compiled numpy, scipy, pandas, matplotlib and the package from source again, 2.5 of a fits
# job's 4.2 CPU seconds (docs/speed.md). The first job to import a module now writes its cache
# (in .venv/ and the ignored __pycache__/ of src/) and the others read it.
paper: export PYTHONDONTWRITEBYTECODE =
paper: $(VENV)/.installed
	$(SNAKE) --logger fakirplane

# Style, formatting, and the architecture's import contracts (pyproject.toml, [tool.importlinter]).
lint: $(VENV)/.installed
	$(VENV)/bin/ruff check src tests workflow/scripts $(wildcard benchmarks)
	$(VENV)/bin/ruff format --check src tests workflow/scripts $(wildcard benchmarks)
	$(VENV)/bin/snakefmt --check Snakefile workflow/
	$(VENV)/bin/lint-imports --no-cache --no-logo


unit: $(VENV)/.installed
	$(VENV)/bin/pytest -q -m "not slow"

# Two workers; the tests sharing a build on one of them (xdist_group), and the units of work
# handed out in the order tests/conftest.py sorts them, the longest first (docs/testing.md).
test: lint
	$(VENV)/bin/pytest -q -ra -n 2 --dist loadgroup --no-loadscope-reorder --durations=15

# Regenerate the bundled synthetic logs (byte-identical to the committed ones).
data: $(VENV)/.installed
	$(PYTHON) -m fakirplane bench config/bench/paper.yaml --out raw_data

bench: $(VENV)/.installed
	$(PYTHON) benchmarks/pipeline_speed.py

# Everything a build, the study or the small test run makes; the committed study tables under
# results/benchmarks/ stay.
clean:
	find results -mindepth 1 -maxdepth 1 ! -name benchmarks -exec rm -rf {} +
	rm -rf logs .snakemake .test/results .test/logs .test/.snakemake
