#!/usr/bin/env bash
# Create or refresh the project's Python 3.11 virtual environment in .venv.
# Idempotent: when requirements and package manifests are unchanged it only checks a stamp.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
PY="${PYTHON:-python3.11}"
STAMP="$VENV/.bootstrap-stamp"

inputs_hash() {
  cat "$ROOT/requirements.txt" "$ROOT/requirements-lock.txt" \
    "$ROOT"/src/*/setup.py "$ROOT"/src/*/setup.cfg "$ROOT"/src/*/package.xml 2>/dev/null \
    | sha256sum | cut -d' ' -f1
}

HASH="$(inputs_hash)"
if [[ -x "$VENV/bin/python" && -f "$STAMP" && "$(cat "$STAMP")" == "$HASH" ]]; then
  exit 0
fi

echo "[bootstrap] setting up $VENV (first run takes a few minutes)" >&2
if [[ ! -x "$VENV/bin/python" ]]; then
  "$PY" -m venv "$VENV"
fi
# The machine's pip configuration lists local indexes that are often absent: drop that noise.
quiet_pip() {
  "$VENV/bin/python" -m pip "$@" 2>&1 | { grep -v 'neither a file nor a directory' || true; } >&2
}
quiet_pip install --quiet -r "$ROOT/requirements.txt" -c "$ROOT/requirements-lock.txt"
PKGS=()
for pkg in "$ROOT"/src/*/; do
  [[ -f "$pkg/setup.py" ]] && PKGS+=(-e "$pkg")
done
if ((${#PKGS[@]})); then
  quiet_pip install --quiet --no-deps --no-build-isolation "${PKGS[@]}"
fi
echo "$HASH" > "$STAMP"
echo "[bootstrap] done" >&2
