# Two commands on a fresh machine: `make run` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python

.PHONY: run test install dev bench lint clean chromium screenshots

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

$(VENV)/.installed: pyproject.toml | $(VENV)/bin/python
	$(PY) -m pip install -q -e .
	touch $@

$(VENV)/.dev-installed: pyproject.toml | $(VENV)/bin/python
	$(PY) -m pip install -q -e '.[dev]'
	touch $@

install: $(VENV)/.installed

dev: $(VENV)/.dev-installed

# The main job on embedded defaults: the experiment server on http://127.0.0.1:8000.
run: install
	$(VENV)/bin/ripplelab serve

test: dev chromium
	$(PY) -m pytest -q

# The browser tests drive Debian's chromium (never a browser download): apt installs it
# when it is missing (CI runs as root on Debian).
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  echo "installing chromium with apt"; \
	  apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends chromium fonts-liberation; }

# A screenshot of every dashboard page on a temporary server with real results.
screenshots: dev chromium
	$(PY) tests/web/screenshots.py docs/screenshots
	RIPPLELAB_SCREENSHOTS=1 $(PY) -m pytest -q tests/web/test_rig3d_view.py -k canvas

bench: dev chromium
	$(PY) benchmarks/methods.py
	$(PY) benchmarks/rig.py
	$(PY) benchmarks/server.py
	$(PY) benchmarks/dashboard.py
	$(PY) benchmarks/viser_playback.py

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

# The store tests run against SQLite and a PostgreSQL 15 they start themselves from Debian's
# packages: apt installs postgresql when it is missing. RIPPLELAB_SKIP_POSTGRES=1 skips the
# PostgreSQL variants off CI (docs/server.md).
.PHONY: postgres-setup
postgres-setup:
	.ci/postgres-setup

test: postgres-setup

# The accessibility test (tests/web/test_web_axe.py) injects axe-core, the npm package pinned in
# tests/web/package.json and its lock: npm ci installs it when it is missing (apt installs npm
# when that is missing). Nothing is fetched while the tests run.
.PHONY: axe-core
axe-core:
	@test -f tests/web/node_modules/axe-core/axe.min.js || { \
	  command -v npm >/dev/null 2>&1 || { echo "installing npm with apt"; \
	    apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends npm; }; \
	  echo "installing axe-core with npm ci (tests/web)"; \
	  cd tests/web && npm ci --no-audit --no-fund; }

test: axe-core
