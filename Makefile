# Two commands on a fresh machine: `make run` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python

.PHONY: run test install dev bench lint clean

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

$(VENV)/.installed: pyproject.toml | $(VENV)/bin/python
	$(PY) -m pip install -q -e . --config-settings editable_mode=compat
	touch $@

$(VENV)/.dev-installed: pyproject.toml | $(VENV)/bin/python
	$(PY) -m pip install -q -e '.[dev]' --config-settings editable_mode=compat
	touch $@

install: $(VENV)/.installed

dev: $(VENV)/.dev-installed

# The main job on embedded defaults: the experiment server on http://127.0.0.1:8000.
run: install
	$(VENV)/bin/ripplelab serve

test: dev
	$(PY) -m pytest -q

bench: install
	$(PY) benchmarks/methods.py
	$(PY) benchmarks/rig.py
	$(PY) benchmarks/server.py

lint: dev
	$(VENV)/bin/ruff check sim server ripplelab tests benchmarks

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis

# The container tests (tests/deploy) need podman, runc, podman-compose, debootstrap (apt-get
# when missing) and a local base image, cached in /var/cache/ripplelab.
# RIPPLELAB_SKIP_CONTAINERS=1 skips both off CI (docs/deployment.md).
.PHONY: containers-setup
containers-setup:
	.ci/containers-setup

test: containers-setup
