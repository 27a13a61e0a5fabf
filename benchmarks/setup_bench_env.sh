#!/usr/bin/env bash
# A separate virtual environment for the comparison benchmarks (pyidi, pyOMA2),
# so the package's own environment stays as requirements.txt pins it.
# An existing .venv-bench (also a symlink to one elsewhere) is reused.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv-bench/bin/python ] || python3 -m venv .venv-bench
.venv-bench/bin/python -m pip install -q -r requirements.txt -r benchmarks/requirements.txt
.venv-bench/bin/python -m pip install -q --no-deps -e .
.venv-bench/bin/python -m pip check
echo "benchmark environment ready: .venv-bench"
