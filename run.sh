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
# the same SIMD paths on every machine (trussnb/_reproducible.py says why)
eval "$("$venv/bin/python" trussnb/_reproducible.py)"
cmd="${1:-}"; shift || true
case "$cmd" in
  main) exec "$venv/bin/python" -m trussnb main "$@" ;;
  test)
    # the browser test (tests/integration/test_browser.py) needs the system Chromium and its driver
    if [ ! -x /usr/bin/chromium ] || [ ! -x /usr/bin/chromedriver ]; then
      if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "run.sh: installing chromium and chromium-driver (apt-get) for the browser test" >&2
        export DEBIAN_FRONTEND=noninteractive
        apt-get install -y -q --no-install-recommends chromium chromium-driver >/dev/null 2>&1 \
          || { apt-get update -q >/dev/null \
               && apt-get install -y -q --no-install-recommends chromium chromium-driver >/dev/null; } \
          || echo "run.sh: could not install chromium; tests/integration/test_browser.py will fail" >&2
      else
        echo "run.sh: no /usr/bin/chromium or /usr/bin/chromedriver, and not root: install the" \
             "packages chromium and chromium-driver, or tests/integration/test_browser.py fails" >&2
      fi
    fi
    "$venv/bin/lint-imports" --no-cache
    "$venv/bin/ruff" check trussnb notebooks tests benchmarks tools conftest.py
    exec "$venv/bin/python" -m pytest "$@" ;;
  lab)
    root=(); [ "$(id -u)" = 0 ] && root=(--allow-root)   # containers run as root
    # Ctrl-C: on a terminal JupyterLab asks to confirm; a second Ctrl-C within 5 s stops
    # it. A shell that starts run.sh in the background makes it ignore SIGINT, which
    # jupyter would inherit and never stop on: the default handler is set again here.
    exec "$venv/bin/python" -c 'import signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)
from jupyterlab.labapp import main
sys.argv[0] = "jupyter-lab"
sys.exit(main())' "${root[@]}" --notebook-dir="$PWD" "$@" ;;
  *) echo "usage: ./run.sh main|test|lab [args]" >&2; exit 2 ;;
esac
