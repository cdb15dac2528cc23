#!/usr/bin/env bash
# Quick start, command 1: set up, then run tonight's check-in (on the demo mission when no
# logs are given): metrics, figures, report PDF, claim verdicts, wiki evidence.
# Any arguments go to `checkin nightly` (see `checkin nightly --help`).
set -euo pipefail
cd "$(dirname "$0")"
bash scripts/bootstrap.sh
exec .venv/bin/checkin nightly "$@"
