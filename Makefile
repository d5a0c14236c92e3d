# mpci-codegen: the two commands are `make codegen` (set up, emit and check the C)
# and `make test`. Everything runs in a virtual environment made here (.venv).

PYTHON ?= $(shell command -v python3.11 || command -v python3)
CC ?= cc
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
CONFIG ?= mpci_codegen/configs/ur5.toml
OUT ?= generated
CHECK_FLAGS := -std=c99 -Wall -Wextra -Werror -O2
export MUJOCO_GL ?= osmesa

.PHONY: all install codegen check test lint experiments demo clean distclean

all: codegen

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e '.[test]'
	touch $@

install: $(STAMP)

## codegen: emit generated/<robot>/ from CONFIG, compile it warning-free, verify it against the reference
codegen: $(STAMP)
	$(PY) -m mpci_codegen codegen --config $(CONFIG) --out $(OUT)
	$(MAKE) --no-print-directory check
	$(PY) -m mpci_codegen verify --config $(CONFIG) --out $(OUT)

## check: every generated .c compiles alone with -std=c99 -Wall -Wextra -Werror
check:
	@for f in $(OUT)/*/*.c; do \
	  echo "$(CC) $(CHECK_FLAGS) -c $$f"; \
	  $(CC) $(CHECK_FLAGS) -c $$f -o /dev/null || exit 1; \
	done

## experiments: the paper's Section IV (scenarios J and F) in MuJoCo with the generated C: results/
experiments: $(STAMP)
	$(PY) -m sim.experiments --out results

## demo: the main job: emit and verify the C, then run the experiments
demo: codegen experiments
	@echo "generated C: $(OUT)/ur5/   results: results/summary.md, results/*.png, results/ur5_letter_f.gif"

## test: the test suite
test: $(STAMP)
	$(PY) -m pytest -q

clean:
	rm -rf .pytest_cache build *.egg-info
	find . -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)

## lint: ruff (installed into .venv on first use)
lint: $(STAMP)
	@$(PY) -m ruff --version >/dev/null 2>&1 || $(PY) -m pip install --quiet ruff
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
