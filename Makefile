# mkalpha_mj: `make test` and `make demo` each set up what they need.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
SYSTEM_PACKAGES := gcc-avr binutils-avr avr-libc simavr libsimavr-dev arduino-core-avr arduino-builder mesa-vulkan-drivers chromium
export MUJOCO_GL ?= egl
export PYTHONHASHSEED := 0

.PHONY: all setup system-packages test test-fuzz lint demo bench firmware models docs clean

all: test

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -e '.[test,ray,gym]'
	-$(BIN)/rerun analytics disable >/dev/null 2>&1
	touch $(STAMP)

setup: $(STAMP) system-packages

# The AVR toolchain, simavr, software Vulkan (headless rerun screenshots) and chromium (the
# API reference's headless check) come from apt
# when we run as root on a Debian-like system; elsewhere their tests skip with a reason.
system-packages:
	@if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	  missing=""; \
	  for p in $(SYSTEM_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	  if [ -n "$$missing" ]; then \
	    echo "installing system packages:$$missing"; \
	    apt-get update -q >/dev/null && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $$missing >/dev/null; \
	  fi; \
	else \
	  echo "note: not root with apt; skipping system packages ($(SYSTEM_PACKAGES))"; \
	fi

lint: $(STAMP)
	$(BIN)/ruff check mkalpha_mj tests studies
	$(BIN)/mypy

# one pytest worker per core (pytest-xdist), each test file on one worker so module fixtures run once
PYTEST_WORKERS ?= auto
test: setup lint
	$(BIN)/python -m pytest -m "not fuzz_extra" -n $(PYTEST_WORKERS) --dist loadfile

# the fuzz suite's extra cases (more of what make test already fuzzes)
test-fuzz: setup
	$(BIN)/python -m pytest -m fuzz_extra tests/contracts/test_fuzz_cli.py

demo: setup
	$(BIN)/python studies/demo.py  # into logs/demo/, which git ignores

bench: setup
	$(BIN)/mkalpha bench --json logs/bench.json

firmware: setup
	$(MAKE) -C firmware

models: $(STAMP)
	$(BIN)/python -m mkalpha_mj.mjcf.models_dir

# The API reference from the docstrings (pdoc, Google style) into $(DOCS)/index.html; any
# warning fails tests/contracts/test_docs.py. pdoc refuses subprocesses during imports unless allowed:
# glfw (imported by gymnasium's MuJoCo renderer) runs one to find its library.
DOCS ?= build/docs
docs: $(STAMP)
	rm -rf $(DOCS)
	PDOC_ALLOW_EXEC=1 $(BIN)/python -m pdoc --docformat google -o $(DOCS) mkalpha_mj
	@echo "API reference: $(DOCS)/index.html"

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .mypy_cache .ruff_cache firmware/build
