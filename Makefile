# kickcap: the two promised commands are `make demo` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup test lint demo bench clean

setup: $(STAMP) $(VENV)/.sysdeps

# (Re)install whenever pyproject.toml is newer than the last install.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# Xvfb lets the tests open a real window; installed where apt-get can (CI runs as
# root), otherwise the window test is skipped and says why.
$(VENV)/.sysdeps: | $(STAMP)
	@command -v Xvfb >/dev/null || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
	  { apt-get install -y -q xvfb >/dev/null 2>&1 || \
	    { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q xvfb >/dev/null 2>&1; }; }; } || \
	  echo "note: Xvfb is not installed; the window test will be skipped"
	touch $@

lint: $(STAMP)
	$(BIN)/ruff check .

test: lint $(VENV)/.sysdeps
	$(BIN)/python -m pytest

demo: setup
	$(BIN)/kickcap demo

bench: $(STAMP)
	$(BIN)/kickcap bench

clean:
	rm -rf $(VENV) out build *.egg-info
