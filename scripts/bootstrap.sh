#!/usr/bin/env bash
# Set up everything breve-checkin needs on a fresh Debian machine with only Python and apt:
# TeX (Debian's packages) for the PDF report, then a project-local .venv with the package
# and its pinned dependencies. Idempotent and quick when nothing changed.
set -euo pipefail
cd "$(dirname "$0")/.."

log() { printf 'bootstrap: %s\n' "$*" >&2; }

py=${PYTHON:-python3}
if ! "$py" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
  log "needs Python >= 3.11 as '$py' (set PYTHON=...)"; exit 1
fi

as_root() { if [ "$(id -u)" = 0 ]; then "$@"; elif command -v sudo >/dev/null; then sudo -n "$@"; else return 1; fi; }

apt_pkgs=()
command -v latexmk >/dev/null || apt_pkgs+=(latexmk texlive-latex-base texlive-latex-recommended texlive-latex-extra texlive-fonts-recommended)
command -v pdftotext >/dev/null || apt_pkgs+=(poppler-utils)
"$py" -c 'import venv, ensurepip' 2>/dev/null || apt_pkgs+=(python3-venv)
if [ ${#apt_pkgs[@]} -gt 0 ]; then
  if command -v apt-get >/dev/null && as_root true 2>/dev/null; then
    log "installing Debian packages: ${apt_pkgs[*]}"
    as_root env DEBIAN_FRONTEND=noninteractive apt-get update -qq >/dev/null
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${apt_pkgs[@]}" >/dev/null
  else
    log "cannot install ${apt_pkgs[*]} (not root, no apt); PDF reports will be skipped"
  fi
fi

# Reinstall only when the package definition changed.
stamp=.venv/.bootstrap-$(sha256sum pyproject.toml | cut -c1-16)
if [ ! -x .venv/bin/python ] || [ ! -f "$stamp" ]; then
  [ -x .venv/bin/python ] || { log "creating .venv"; "$py" -m venv .venv; }
  log "installing breve-checkin and its dependencies into .venv"
  .venv/bin/python -m pip install -q --upgrade pip >/dev/null
  .venv/bin/python -m pip install -q -e ".[test]"
  rm -f .venv/.bootstrap-*; touch "$stamp"
fi
