#!/usr/bin/env bash
# System services and browsers the CI tests need (Debian packages; CI runs as root).
# Safe to run twice.  On a machine without apt-get it does nothing.
set -euo pipefail
command -v apt-get >/dev/null 2>&1 || exit 0
need=()
command -v chromium >/dev/null 2>&1 || need+=(chromium)
command -v pg_ctlcluster >/dev/null 2>&1 || need+=(postgresql)
if [ ${#need[@]} -gt 0 ]; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
fi
