# mpci-codegen: the two commands are `make demo` (set up, emit and verify the C, run the
# paper's experiments) and `make test`. Everything runs in a virtual environment made here (.venv).

PYTHON ?= $(shell command -v python3.11 || command -v python3)
CC ?= cc
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
CONFIGS ?= mpci_codegen/configs/ur5.toml mpci_codegen/configs/ur5_f32.toml
OUT ?= generated
# where codegen's verify and the experiments write their reports: results/ (committed) for a developer
# who means to refresh them; make demo writes DEMO (untracked) instead, and re-renders no docs from it
RESULTS ?= results
DEMO ?= demo
DOCS = @if [ "$(RESULTS)" = results ]; then $(MAKE) --no-print-directory docs; fi
CHECK_FLAGS := -std=c99 -Wall -Wextra -Wpedantic -Werror -O2
FLOAT_FLAGS := -Wdouble-promotion -Wfloat-conversion
export MUJOCO_GL ?= osmesa

.PHONY: all install codegen check test test-fast lint experiments arms damping-study identification-study delay-study force-study real-loop demo firmware-report bench soak docs clean distclean

all: codegen

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e '.[test]'
	touch $@

install: $(STAMP)

## codegen: emit generated/<robot>/ for each of CONFIGS, compile it warning-free, verify it against the reference
codegen: $(STAMP)
	@for c in $(CONFIGS); do $(PY) -m mpci_codegen codegen --config $$c --out $(OUT) || exit 1; done
	$(MAKE) --no-print-directory check
	@for c in $(CONFIGS); do $(PY) -m mpci_codegen verify --config $$c --out $(OUT) --results $(RESULTS) || exit 1; done
	$(DOCS)

## check: every generated .c compiles alone with -std=c99 -Wall -Wextra -Wpedantic -Werror (float builds:
## also -Wdouble-promotion -Wfloat-conversion, so nothing computes in double)
check:
	@for f in $(OUT)/*/*.c; do \
	  extra=""; case $$f in *_f32/*) extra="$(FLOAT_FLAGS)";; esac; \
	  echo "$(CC) $(CHECK_FLAGS) $$extra -c $$f"; \
	  $(CC) $(CHECK_FLAGS) $$extra -I$$(dirname $$f) -c $$f -o /dev/null || exit 1; \
	done

## experiments: the paper's Section IV (scenarios J and F) in MuJoCo with the generated C: $(RESULTS)/
experiments: $(STAMP)
	$(PY) -m mpci_codegen.experiments.paper --out $(RESULTS)
	$(PY) -m mpci_codegen.experiments.integral_study --out $(RESULTS)
	$(PY) -m mpci_codegen.experiments.constrained_runs --out $(RESULTS)
	$(DOCS)

## arms: every arm of the table (docs/arms.md): codegen, verify, joint-space closed loops; the recipe's three arms
## (docs/new-arm.md); the joint terms' and the z1's period study
arms: $(STAMP)
	$(PY) -m mpci_codegen.experiments.arms --out results
	$(PY) -m mpci_codegen.experiments.recipe --out results
	$(PY) -m mpci_codegen.experiments.friction_study --out results
	$(PY) -m mpci_codegen.experiments.period_study --out results
	@$(MAKE) --no-print-directory docs

## damping-study: the integral's rules under limits on 34 damped and loaded UR5 plants (about 6 min):
## results/damping_study.json, docs/design/integral-under-damping.md
damping-study: $(STAMP)
	$(PY) -m mpci_codegen.experiments.damping_study --out results
	@$(MAKE) --no-print-directory docs

## identification-study: the identified design and the braking rows beside the rule on the 34 plants, two moves
## (about 6 min on two cores): results/identification_study.json, docs/design/integral-under-damping.md
identification-study: $(STAMP)
	$(PY) -m mpci_codegen.experiments.identification_study --out results
	@$(MAKE) --no-print-directory docs

## force-study: how force enters MPC-I's prediction, four designs on the normal axis (under a minute):
## results/force_study.json, docs/design/force.md
force-study: $(STAMP)
	$(PY) -m mpci_codegen.experiments.force_study --out results
	@$(MAKE) --no-print-directory docs

## delay-study: how a known delay is compensated, the alternatives on three arms at their robots' rates (about
## 5 min): results/delay_study.json, docs/design/delay.md
delay-study: $(STAMP)
	$(PY) -m mpci_codegen.experiments.delay_study --out results
	@$(MAKE) --no-print-directory docs

## real-loop: every law in the loop a real arm closes, beside the baselines, on three arms at their robots' rates
## (about 7 min on two cores): results/real_loop.json, docs/real-loop.md
real-loop: $(STAMP)
	$(PY) -m mpci_codegen.experiments.real_loop --out results
	@$(MAKE) --no-print-directory docs

## soak: 30 minutes of simulated time, the F back and forth on the noisy mismatch plant, run twice: results/soak.md
soak: $(STAMP)
	$(PY) -m mpci_codegen.experiments.soak --minutes 30 --out results
	@$(MAKE) --no-print-directory docs

## demo: the main job: emit and verify the C, then run the experiments, into $(DEMO)/ (not the committed results/);
## its last line says how long it took
demo:
	@start=$$(date +%s); \
	PYTHONUNBUFFERED=1 $(MAKE) --no-print-directory codegen experiments RESULTS=$(DEMO) || exit 1; \
	s=$$(( $$(date +%s) - start )); \
	echo "generated C: $(OUT)/ur5/   results: $(DEMO)/summary.md, $(DEMO)/*.png, $(DEMO)/ur5_letter_f.gif"; \
	echo "make demo took $$s s ($$((s / 60)) min $$((s % 60)) s)"

## firmware-report: build the examples for Cortex-M7 (double) and M4F (float): code size, stack and instructions
## per step of every law (QEMU -icount), and the constrained laws' worst of 10,000 adversarial draws (about 15 min)
firmware-report: $(STAMP)
	$(PY) -m mpci_codegen.check.firmware --out results $(OUT)/ur5 $(OUT)/ur5_f32
	$(PY) -m mpci_codegen.check.cycles --out results $(OUT)/ur5 $(OUT)/ur5_f32
	$(PY) -m mpci_codegen.check.worst_case --out results --generated $(OUT)
	@$(MAKE) --no-print-directory docs

## bench: per-step cost of every law (C -O2/-O3, callgrind instructions, Python runtime, NumPy reference), scaling
bench: $(STAMP)
	$(PY) -m mpci_codegen.check.bench --out results
	$(PY) -m mpci_codegen.experiments.constrained_bench --out results
	@$(MAKE) --no-print-directory docs

## docs: re-render the tables of README.md and docs/ and the results/*.md reports from results/*.json
## (after make bench, make experiments or make soak; tests/test_docs.py fails while they differ)
docs: $(STAMP)
	$(PY) -m mpci_codegen.docs_tables

## test: the whole test suite
test: $(STAMP)
	$(PY) -m pytest -q

## test-fast: the developer's loop, under a minute: everything but the slow, QEMU, valgrind and sanitizer groups
test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow and not qemu and not valgrind and not sanitizer"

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
