# ripplelab's default stack: one `server` (API + the local process pool of workers), its SQLite
# database and artifacts on the named volume `data`.
#
#   docker compose up                      # or: podman-compose up
#   docker compose --profile postgres up   # adds PostgreSQL 15 and a server on it
#
# The `postgres` profile adds a PostgreSQL 15 service (`postgres`, its data on the volume
# `pgdata`) and `server-postgres`, the server with RIPPLELAB_DATABASE_URL pointed at it and
# its artifacts on the volume `data-postgres`, published on RIPPLELAB_PG_HTTP_PORT (8001) and
# RIPPLELAB_PG_VISER_HTTP_PORT (8081). `docker compose --profile postgres up server-postgres`
# starts that server and its database only.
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
#   RIPPLELAB_PG_HTTP_PORT     host port of server-postgres's API (8001)
#   RIPPLELAB_PG_VISER_HTTP_PORT  ... of its viser 3D view       (8081)
#   RIPPLELAB_POSTGRES_IMAGE   image of the postgres service      (postgres:15)
#   RIPPLELAB_POSTGRES_PASSWORD  its password                     (ripplelab; set your own)
#   RIPPLELAB_DASK_WORKERS     Dask workers of the `dask` profile (2)
#
# A further backend goes in as a profile, as `postgres` does: its service under `services:`
# with `profiles: [<name>]`, and a server variant built from the `x-server` block below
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
    - RIPPLELAB_DATABASE_URL
    - RIPPLELAB_LEASE_S
    - RIPPLELAB_EXECUTOR
    - RIPPLELAB_WORKERS
    - RIPPLELAB_DASK_SCHEDULER
    - RIPPLELAB_DASK_LOCAL
    - RIPPLELAB_MAX_UPLOAD_BYTES
    - RIPPLELAB_MAX_ENCODER_STATES
    - RIPPLELAB_CORS_ORIGINS
    - RIPPLELAB_BUSY_TIMEOUT_MS
    - RIPPLELAB_RECORD_RETRY_S
    - RIPPLELAB_POLL_INTERVAL_S
    - RIPPLELAB_LOG_LEVEL
  ports:
    - "${RIPPLELAB_BIND:-127.0.0.1}:${RIPPLELAB_HTTP_PORT:-8000}:${RIPPLELAB_PORT:-8000}"
    - "${RIPPLELAB_BIND:-127.0.0.1}:${RIPPLELAB_VISER_HTTP_PORT:-8080}:${RIPPLELAB_VISER_PORT:-8080}"
  restart: unless-stopped
  # the health check is the image's HEALTHCHECK: GET /api/v1/health, unhealthy on its 503
  # while the database does not answer (a stopped PostgreSQL, a SQLite file locked)

services:
  server:
    <<: *server
    volumes:
      - data:/data

  # --- profile `dask`: the jobs on a Dask cluster (docs/scale.md) -------------------------
  #   RIPPLELAB_DASK_SCHEDULER=tcp://scheduler:8786 \
  #     docker compose --profile dask up --scale worker=N
  # A scheduler and N workers from the server's image; the server runs its jobs on them
  # when RIPPLELAB_DASK_SCHEDULER points at the scheduler. The workers need no volume:
  # inputs travel with the tasks, outputs come back to the server, which stores them
  # (their /data is a tmpfs, so the image's VOLUME leaves no anonymous volume behind).
  # RIPPLELAB_DASK_WORKERS sets the workers' count in this file (default 2): podman-compose
  # removes, at `down`, the replicas the file names, so give it there rather than `--scale`.
  scheduler:
    image: ${RIPPLELAB_IMAGE:-ripplelab:latest}
    profiles: [dask]
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786",
              "--dashboard-address", ":8787"]
    tmpfs: [/data]
    healthcheck:
      test: ["CMD", "python", "-c",
             "import socket; socket.create_connection(('127.0.0.1', 8786), 4)"]
      interval: 10s
      timeout: 5s
      retries: 3
    restart: unless-stopped

  worker:
    image: ${RIPPLELAB_IMAGE:-ripplelab:latest}
    profiles: [dask]
    command: ["dask", "worker", "tcp://scheduler:8786", "--nthreads", "1"]
    scale: ${RIPPLELAB_DASK_WORKERS:-2}
    tmpfs: [/data]
    environment:
      # Dask's advice for numpy work ("Memory not released back to the OS"): set before
      # the worker process starts (the nanny spawns it with this environment)
      MALLOC_TRIM_THRESHOLD_: "65536"
      # one task per worker thread: the compiled rig kernel runs on one core per task,
      # and so do numpy's BLAS/LAPACK calls (what a Dask nanny sets by default)
      NUMBA_NUM_THREADS: "1"
      OMP_NUM_THREADS: "1"
      OPENBLAS_NUM_THREADS: "1"
      MKL_NUM_THREADS: "1"
    healthcheck:
      disable: true
    depends_on:
      scheduler:
        condition: service_started
    restart: unless-stopped

  postgres:
    profiles: [postgres]
    image: ${RIPPLELAB_POSTGRES_IMAGE:-postgres:15}
    environment:
      POSTGRES_USER: ripplelab
      POSTGRES_PASSWORD: ${RIPPLELAB_POSTGRES_PASSWORD:-ripplelab}
      POSTGRES_DB: ripplelab
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-h", "127.0.0.1", "-U", "ripplelab", "-d", "ripplelab"]
      interval: 2s
      timeout: 5s
      retries: 30
    restart: unless-stopped

  server-postgres:
    <<: *server
    profiles: [postgres]
    depends_on:
      - postgres
    # the server's settings as above, with the database pointed at the postgres service
    # (the server waits for it at start, then applies the migrations)
    environment:
      - RIPPLELAB_DATABASE_URL=postgresql+psycopg://ripplelab:${RIPPLELAB_POSTGRES_PASSWORD:-ripplelab}@postgres:5432/ripplelab
      - RIPPLELAB_PORT
      - RIPPLELAB_VISER_PORT
      - RIPPLELAB_VISER
      - RIPPLELAB_TOKEN
      - RIPPLELAB_LEASE_S
      - RIPPLELAB_EXECUTOR
      - RIPPLELAB_WORKERS
      - RIPPLELAB_DASK_SCHEDULER
      - RIPPLELAB_DASK_LOCAL
      - RIPPLELAB_MAX_UPLOAD_BYTES
      - RIPPLELAB_MAX_ENCODER_STATES
      - RIPPLELAB_CORS_ORIGINS
      - RIPPLELAB_BUSY_TIMEOUT_MS
      - RIPPLELAB_RECORD_RETRY_S
      - RIPPLELAB_POLL_INTERVAL_S
      - RIPPLELAB_LOG_LEVEL
    ports:
      - "${RIPPLELAB_BIND:-127.0.0.1}:${RIPPLELAB_PG_HTTP_PORT:-8001}:${RIPPLELAB_PORT:-8000}"
      - "${RIPPLELAB_BIND:-127.0.0.1}:${RIPPLELAB_PG_VISER_HTTP_PORT:-8081}:${RIPPLELAB_VISER_PORT:-8080}"
    volumes:
      - data-postgres:/data

volumes:
  data:
  data-postgres:
  pgdata:
