# ripplelab's default stack: one `server` (API + the local process pool of workers), its SQLite
# database and artifacts on the named volume `data`.
#
#   docker compose up            # or: podman-compose up
#
# Published on 127.0.0.1 only unless RIPPLELAB_BIND says otherwise; set RIPPLELAB_TOKEN before
# publishing on another address. Every server setting is read from the environment of
# `docker compose` (the shell, or a .env file next to this file) and passed through when set;
# unset, the server's own default applies (docs/deployment.md lists them).
#
# Variables of this file itself (not server settings):
#   RIPPLELAB_IMAGE            image to run / tag the build as    (ripplelab:latest)
#   RIPPLELAB_BASE             base image of the build            (python:3.12-slim)
#   RIPPLELAB_BIND             host address ports are published on (127.0.0.1)
#   RIPPLELAB_HTTP_PORT        host port of the API               (8000)
#   RIPPLELAB_VISER_HTTP_PORT  host port of the viser 3D view     (8080)
#
# A further backend goes in as a profile: its service under `services:` with
# `profiles: [<name>]`, and a server variant built from the `x-server` block below
# (`<<: *server`) whose environment points at it.

x-server: &server
  image: ${RIPPLELAB_IMAGE:-ripplelab:latest}
  build:
    context: .
    args:
      BASE: ${RIPPLELAB_BASE:-python:3.12-slim}
  # fixed by the image: RIPPLELAB_DATA=/data (the volume), and its command binds 0.0.0.0
  # inside the container (`ripplelab serve --host 0.0.0.0`); every other setting:
  environment:
    - RIPPLELAB_PORT
    - RIPPLELAB_VISER_PORT
    - RIPPLELAB_VISER
    - RIPPLELAB_TOKEN
    - RIPPLELAB_EXECUTOR
    - RIPPLELAB_WORKERS
    - RIPPLELAB_DASK_SCHEDULER
    - RIPPLELAB_DASK_LOCAL
    - RIPPLELAB_MAX_UPLOAD_BYTES
    - RIPPLELAB_MAX_ENCODER_STATES
    - RIPPLELAB_CORS_ORIGINS
    - RIPPLELAB_BUSY_TIMEOUT_MS
    - RIPPLELAB_POLL_INTERVAL_S
    - RIPPLELAB_LOG_LEVEL
  ports:
    - "${RIPPLELAB_BIND:-127.0.0.1}:${RIPPLELAB_HTTP_PORT:-8000}:${RIPPLELAB_PORT:-8000}"
    - "${RIPPLELAB_BIND:-127.0.0.1}:${RIPPLELAB_VISER_HTTP_PORT:-8080}:${RIPPLELAB_VISER_PORT:-8080}"
  restart: unless-stopped
  # the health check is the image's HEALTHCHECK: GET /api/v1/health

services:
  server:
    <<: *server
    volumes:
      - data:/data

volumes:
  data:
