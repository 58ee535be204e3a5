#!/usr/bin/env bash
# Run a navigation change's benches frozen on one commit:
#   bash benchmarks/judge_commit.sh COMMIT OUTDIR SUITE...
# The commit is exported by `git archive` into $SNAP_ROOT/pfoa-snap-<hash> (default: $TMPDIR or
# /tmp) and run from there with PYTHONPATH on it and this checkout's .venv (VENV=... for
# another), so that edits in any checkout cannot leak into a bench halfway through. Everything
# in process is deterministic: the same commit and suite give the same episodes at any load.
# Compare two runs with benchmarks/compare_episodes.py (episodes.jsonl) or diff (the .md tables).
# Suites (each writes OUTDIR/<suite>/ or OUTDIR/<suite>.md):
#   movers    soccer-movers seeds 0-9           movers30  soccer-movers seeds 0-29
#   s22       soccer-22 seeds 0-9               swap      swaps of 8 and 12, 3 episodes, fleet on
#   dyn       dynamic K = 0,2,5,10, 30 episodes, pfoa and the plain potential field
#   k10       dynamic K = 10, 150 episodes      paper     the paper bench, 2 seeds
#   gen12 / gen12n   generated layouts, 12 per family, noise off / on
#   gen50 / gen50n   generated layouts, 50 per family, noise off / on
# JOBS=N: worker processes for the bench commands (default 1, at most 2).
set -euo pipefail
usage() { echo "usage: bash benchmarks/judge_commit.sh COMMIT OUTDIR SUITE..." >&2; exit 2; }
[ "$#" -ge 3 ] || usage
commit=$1
out=$2
shift 2
known=" movers movers30 s22 swap dyn k10 paper gen12 gen12n gen50 gen50n "
for s in "$@"; do
  case "$known" in
    *" $s "*) ;;
    *) echo "judge_commit: unknown suite '$s' (known:$known)" >&2; exit 2 ;;
  esac
done
repo=$(cd "$(dirname "$0")/.." && pwd)
full=$(git -C "$repo" rev-parse --verify --quiet "$commit^{commit}") \
  || { echo "judge_commit: '$commit' is not a commit of $repo" >&2; exit 2; }
venv=$(cd "${VENV:-$repo/.venv}" 2>/dev/null && pwd) \
  || { echo "judge_commit: no virtual environment at ${VENV:-$repo/.venv}" >&2; exit 2; }
snap=${SNAP_ROOT:-${TMPDIR:-/tmp}}/pfoa-snap-${full:0:12}
if [ ! -d "$snap" ]; then
  tmp=$(mktemp -d "$snap.XXXXXX")
  git -C "$repo" archive "$full" | tar -x -C "$tmp"
  mv "$tmp" "$snap" 2>/dev/null || rm -rf "$tmp"  # another run made it first: use that one
fi
mkdir -p "$out"
out=$(cd "$out" && pwd)
echo "$full" > "$out/COMMIT"
export PYTHONPATH=$snap MPLBACKEND=Agg
cd "$snap"
py=$venv/bin/python
bench() { "$venv/bin/pfoa-soccer" bench "$@" --no-progress --jobs "${JOBS:-1}"; }
gen() { bench generalize --out "$out/$1" --methods pfoa --no-figures "${@:2}"; }
for s in "$@"; do
  echo "== $s $(date -u +%T)"
  case $s in
    movers) "$py" benchmarks/soccer_seeds.py soccer-movers --seeds 10 > "$out/movers.md" ;;
    movers30) "$py" benchmarks/soccer_seeds.py soccer-movers --seeds 30 > "$out/movers30.md" ;;
    s22) "$py" benchmarks/soccer_seeds.py soccer-22 --seeds 10 > "$out/s22.md" ;;
    swap) bench swap --out "$out/swap" --sizes 8,12 --episodes 3 --methods pfoa --fleet on ;;
    dyn) bench dynamic --out "$out/dyn" --movers 0,2,5,10 --episodes 30 --methods pfoa apf ;;
    k10) bench dynamic --out "$out/k10" --movers 10 --episodes 150 --methods pfoa ;;
    paper) bench paper --out "$out/paper" --seeds 2 --no-figures ;;
    gen12) gen gen12 --layouts 12 ;;
    gen12n) gen gen12n --layouts 12 --noise ;;
    gen50) gen gen50 ;;
    gen50n) gen gen50n --noise ;;
  esac
done
echo "== done $(date -u +%T)"
