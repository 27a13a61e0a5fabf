#!/usr/bin/env bash
# trussnb's two commands; each sets up (or reuses) .venv from requirements.txt.
#   ./run.sh main [--profile quick|full]   the main job (see README)
#   ./run.sh test [pytest args]            the import contracts, then the test suite
#   ./run.sh lab [jupyter lab args]        JupyterLab on the notebooks (also as root)
set -euo pipefail
cd "$(dirname "$0")"
venv="${TRUSSNB_VENV:-.venv}"
python="${PYTHON:-$(command -v python3.11 || command -v python3)}"
if [ ! -x "$venv/bin/python" ]; then
  echo "run.sh: creating $venv with $("$python" --version)" >&2
  "$python" -m venv "$venv"
fi
want="$(cat requirements.txt pyproject.toml | sha256sum | cut -d' ' -f1)"
if [ "$(cat "$venv/.requirements.sha" 2>/dev/null)" != "$want" ]; then
  echo "run.sh: installing requirements.txt into $venv" >&2
  "$venv/bin/python" -m pip install -q --upgrade pip
  "$venv/bin/python" -m pip install -q -r requirements.txt
  "$venv/bin/python" -m pip install -q --no-deps -e .
  echo "$want" > "$venv/.requirements.sha"
fi
cmd="${1:-}"; shift || true
case "$cmd" in
  main) exec "$venv/bin/python" -m trussnb main "$@" ;;
  test) "$venv/bin/lint-imports" --no-cache
        exec "$venv/bin/python" -m pytest "$@" ;;
  lab)
    root=(); [ "$(id -u)" = 0 ] && root=(--allow-root)   # containers run as root
    exec "$venv/bin/jupyter" lab "${root[@]}" --notebook-dir="$PWD" "$@" ;;
  *) echo "usage: ./run.sh main|test|lab [args]" >&2; exit 2 ;;
esac
