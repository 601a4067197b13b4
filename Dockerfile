# ripplelab's experiment server: API (uvicorn) + SQLite in /data + the local process pool.
#
#   docker build -t ripplelab .
#   docker run -p 127.0.0.1:8000:8000 -v ripplelab-data:/data ripplelab
#
# Behind a TLS-intercepting proxy, hand its CA to pip as a build secret (never a layer):
#   docker build --secret id=ca,src=/etc/ssl/certs/ca-certificates.crt -t ripplelab .
# Where no registry can be reached, build FROM a local stand-in for the base (same Debian,
# python3 + python3-venv, `python` on PATH), see docs/deployment.md:
#   podman build --format docker --build-arg BASE=localhost/python:3.11-bookworm ...
ARG BASE=python:3.12-slim

# ---------------------------------------------------------------------------------------
# build: the dependency wheels (a layer that stays cached until pyproject.toml changes),
# then the project's own wheel. Downloaded wheels are also kept in a build cache mount
# (a wheelhouse that pip prefers over the index for the same version), so a change of
# pyproject.toml downloads only what is new.
FROM ${BASE} AS build
WORKDIR /src
COPY pyproject.toml ./
RUN --mount=type=secret,id=ca,required=false \
    --mount=type=cache,target=/root/.cache/ripplelab-wheels,sharing=locked \
    set -eu; \
    export PIP_CONFIG_FILE=/dev/null PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1 \
        PIP_NO_CACHE_DIR=1 PIP_FIND_LINKS=/root/.cache/ripplelab-wheels; \
    if [ -s /run/secrets/ca ]; then export PIP_CERT=/run/secrets/ca; fi; \
    python -m venv /opt/build; \
    mkdir -p /wheels /dist; \
    /opt/build/bin/pip wheel -q --wheel-dir /wheels "setuptools>=68" wheel; \
    /opt/build/bin/pip install -q --no-index --find-links /wheels "setuptools>=68" wheel; \
    python -c 'import tomllib; \
print("\n".join(tomllib.load(open("pyproject.toml", "rb"))["project"]["dependencies"]))' \
        > /wheels/requirements.txt; \
    /opt/build/bin/pip wheel -q --wheel-dir /wheels -r /wheels/requirements.txt; \
    cp -n /wheels/*.whl /root/.cache/ripplelab-wheels/
COPY . .
RUN set -eu; \
    PIP_CONFIG_FILE=/dev/null /opt/build/bin/pip wheel -q --no-deps --no-build-isolation \
        --wheel-dir /dist .; \
    cd /dist && sha256sum *.whl > SHA256SUMS

# ---------------------------------------------------------------------------------------
# runtime: a venv in /opt/ripplelab installed from the wheels alone (no index, no network),
# a non-root user, the data volume.
FROM ${BASE} AS runtime
ENV VIRTUAL_ENV=/opt/ripplelab \
    PATH=/opt/ripplelab/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    PYTHONUNBUFFERED=1 \
    PIP_CONFIG_FILE=/dev/null \
    PIP_DISABLE_PIP_VERSION_CHECK=1
RUN useradd --system --uid 10001 --user-group --create-home --home-dir /home/ripplelab \
        --shell /usr/sbin/nologin ripplelab \
    && install -d -o ripplelab -g ripplelab -m 0750 /data
# the copied lists key the cache of the two install layers on what they install
COPY --from=build /wheels/requirements.txt /opt/ripplelab-requirements.txt
RUN --mount=type=bind,from=build,source=/wheels,target=/wheels \
    python -m venv /opt/ripplelab \
    && pip install -q --no-index --find-links /wheels -r /opt/ripplelab-requirements.txt
COPY --from=build /dist/SHA256SUMS /opt/ripplelab-wheel.sha256
RUN --mount=type=bind,from=build,source=/dist,target=/dist \
    pip install -q --no-index --no-deps /dist/*.whl \
    && python -c "import ripplelab.server.main, ripplelab.sim"

USER ripplelab
WORKDIR /home/ripplelab
ENV RIPPLELAB_DATA=/data \
    RIPPLELAB_PORT=8000 \
    RIPPLELAB_VISER_PORT=8080
VOLUME ["/data"]
# API, viser 3D view
EXPOSE 8000 8080
# GET (not HEAD) on the health route; any error, non-2xx answer or status other than ok fails:
# a 503 while the database does not answer (or the job monitor stopped) is unhealthy.
HEALTHCHECK --interval=30s --timeout=5s --start-period=60s --retries=3 \
    CMD ["python", "-c", "import json, os, sys, urllib.request as u; r = u.urlopen('http://127.0.0.1:%s/api/v1/health' % os.environ.get('RIPPLELAB_PORT', '8000'), timeout=4); sys.exit(json.load(r).get('status') != 'ok')"]
CMD ["ripplelab", "serve", "--host", "0.0.0.0"]
