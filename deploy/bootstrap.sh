#!/usr/bin/env bash
# Set up the project's virtual environment (.venv) from pyproject.toml, then run one job:
#   bash deploy/bootstrap.sh run [ARGS...]   a full match (router, sim, nav services, referee)
#   bash deploy/bootstrap.sh test [PYTEST ARGS...]   lint, type checks and the test suite
#     (without PYTEST ARGS: the whole suite over PFOA_TEST_WORKERS pytest-xdist workers, default 2,
#     one test file per worker; with them: exactly what they say, in one process)
set -euo pipefail
cd "$(dirname "$0")/.."

job=${1:-run}
shift || true

PY=${PYTHON:-}
if [ -z "$PY" ]; then
  for cand in python3.11 python3.12 python3.13 python3; do
    if command -v "$cand" >/dev/null 2>&1; then PY=$cand; break; fi
  done
fi
[ -n "$PY" ] || { echo "bootstrap: no python3 found (Python >= 3.11 is needed)" >&2; exit 1; }
"$PY" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)' \
  || { echo "bootstrap: $PY is older than Python 3.11" >&2; exit 1; }

if [ ! -x .venv/bin/python ]; then
  echo "bootstrap: creating .venv with $("$PY" --version)"
  "$PY" -m venv .venv
fi
stamp=.venv/.pfoa-soccer-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  echo "bootstrap: installing pfoa-soccer and its dependencies into .venv"
  .venv/bin/python -m pip install --quiet --disable-pip-version-check -e '.[test]'
  touch "$stamp"
fi

case "$job" in
  run)
    exec .venv/bin/pfoa-soccer run "$@"
    ;;
  test)
    export MPLBACKEND=Agg
    echo "== ruff check"; .venv/bin/ruff check .
    echo "== ruff format --check"; .venv/bin/ruff format --check .
    echo "== mypy (pfoa, estimation, schemas)"; .venv/bin/mypy
    echo "== pytest"
    if [ "$#" -eq 0 ]; then
      set -- -n "${PFOA_TEST_WORKERS:-2}" --dist loadfile
    fi
    set +e
    .venv/bin/python -m pytest "$@"
    rc=$?
    set -e
    if [ "$rc" -eq 5 ]; then
      echo "bootstrap: pytest collected no tests; that is a failure" >&2
      exit 1
    fi
    exit "$rc"
    ;;
  *)
    echo "usage: bash deploy/bootstrap.sh run|test [ARGS...]" >&2
    exit 2
    ;;
esac
