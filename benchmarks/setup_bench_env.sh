#!/usr/bin/env bash
# A separate virtual environment for the comparison benchmarks (pyidi, ...),
# so the package's own environment stays as requirements.txt pins it.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m venv .venv-bench
.venv-bench/bin/python -m pip install -q -r requirements.txt -r benchmarks/requirements.txt
.venv-bench/bin/python -m pip install -q --no-deps -e .
echo "benchmark environment ready: .venv-bench"
