# Two commands: `make demo` and `make test`. Each creates .venv when missing.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint clean

$(STAMP): pyproject.toml
	test -d $(VENV) || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev,ray,nmpc]'
	touch $(STAMP)

# verify: 128 of the box's 256 default samples with the paper's four methods, ~3 min on 2
# cores. `atcr-mj verify tow_circle` without --method also runs NMPC+ASMDOB: its solves
# (2.5 s per 15 s sample against PPC+ASMDOB's 1.0 s, measured) would add ~5 min here.
DEMO_METHODS := ppc+asmdob,ppc+eso,pid+none,smc+none

# The demo's verify starts afresh: a verify folder resumes only its own spec, so a folder
# left by an older version (other methods or box) would be refused with exit 2.
demo: $(STAMP)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/atcr-mj compare paper_circle
	rm -rf renders/tow_circle/verify-demo
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/atcr-mj verify tow_circle --samples 128 \
		--method $(DEMO_METHODS) --out renders/tow_circle/verify-demo

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

clean:  # keeps the committed renders/showcase
	rm -rf $(VENV) .pytest_cache
	find renders -mindepth 1 -maxdepth 1 ! -name showcase -exec rm -rf {} +
