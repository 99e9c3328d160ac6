#!/usr/bin/env bash
# System services and browsers the CI tests need (Debian packages; CI runs as root).
# Safe to run twice.  On a machine without apt-get it does nothing.
set -euo pipefail
command -v apt-get >/dev/null 2>&1 || exit 0
need=()
command -v chromium >/dev/null 2>&1 || need+=(chromium)
command -v chromedriver >/dev/null 2>&1 || need+=(chromium-driver)
command -v pg_ctlcluster >/dev/null 2>&1 || need+=(postgresql)
if [ ${#need[@]} -gt 0 ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
fi

# PostgreSQL for the distributed-tuning test (tests/test_tune_distributed.py): a cluster
# listening on loopback only, a role and a database it knows (NEUROADAPT_TEST_PG_URL,
# default postgresql://neuroadapt:neuroadapt@127.0.0.1:5432/neuroadapt_test).
if command -v pg_lsclusters >/dev/null 2>&1; then
    if [ -z "$(pg_lsclusters -h 2>/dev/null)" ]; then
        ver=$(ls /usr/lib/postgresql | sort -V | tail -n 1)
        pg_createcluster "$ver" main -- --auth-local=peer --auth-host=scram-sha-256 >/dev/null
    fi
    read -r pg_ver pg_name pg_port pg_status _ < <(pg_lsclusters -h | head -n 1)
    if [ "$pg_status" != "online" ]; then
        pg_ctlcluster "$pg_ver" "$pg_name" start -o "-c listen_addresses=127.0.0.1"
    fi
    as_pg() { runuser -u postgres -- "$@"; }
    for _ in $(seq 1 30); do
        as_pg pg_isready -q -p "$pg_port" && break
        sleep 1
    done
    as_pg psql -q -p "$pg_port" -v ON_ERROR_STOP=1 -tAc \
        "SELECT 1 FROM pg_roles WHERE rolname = 'neuroadapt'" | grep -q 1 ||
        as_pg psql -q -p "$pg_port" -v ON_ERROR_STOP=1 -c \
            "CREATE ROLE neuroadapt LOGIN PASSWORD 'neuroadapt'"
    as_pg psql -q -p "$pg_port" -v ON_ERROR_STOP=1 -tAc \
        "SELECT 1 FROM pg_database WHERE datname = 'neuroadapt_test'" | grep -q 1 ||
        as_pg psql -q -p "$pg_port" -v ON_ERROR_STOP=1 -c \
            "CREATE DATABASE neuroadapt_test OWNER neuroadapt"
fi
