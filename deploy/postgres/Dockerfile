# A stand-in for the official postgres:15 image, from Debian's own PostgreSQL 15 packages,
# for machines where no registry can be reached (docs/deployment.md). It takes the same
# settings as the official image (POSTGRES_USER, POSTGRES_PASSWORD, POSTGRES_DB, PGDATA
# /var/lib/postgresql/data), so compose.yaml's `postgres` service runs either:
#
#   podman build --network host --build-arg BASE=localhost/python:3.11-bookworm \
#       -t localhost/postgres:15-bookworm deploy/postgres
#   RIPPLELAB_POSTGRES_IMAGE=localhost/postgres:15-bookworm podman-compose --profile postgres up
ARG BASE=debian:bookworm-slim
FROM ${BASE}
RUN set -eu; \
    apt-get update -qq; \
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
        postgresql-15 >/dev/null; \
    rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb; \
    rm -rf /var/lib/postgresql/15; \
    install -d -o postgres -g postgres -m 0700 /var/lib/postgresql/data; \
    install -d -o postgres -g postgres -m 2775 /var/run/postgresql
COPY entrypoint.sh /usr/local/bin/postgres-entrypoint
ENV PATH=/usr/lib/postgresql/15/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    PGDATA=/var/lib/postgresql/data
VOLUME /var/lib/postgresql/data
EXPOSE 5432
HEALTHCHECK --interval=2s --timeout=5s --retries=30 CMD pg_isready -h 127.0.0.1 -q
ENTRYPOINT ["/usr/local/bin/postgres-entrypoint"]
CMD ["postgres"]
