#!/usr/bin/env bash
# Mutation testing with mutmut 3 (pip install -e ".[mutation]"), outside the default test run.
#
# Mutates what [tool.mutmut] in pyproject.toml names (slvsc_torch/rng.py, evaluation/, learning/,
# control/) and runs the fast test selection named there on each mutant; a mutant that no test kills
# is a behaviour no test pins. docs/mutation.md lists the survivors of the last run and why each may
# stay. All of it is about 2300 mutants: well over an hour on one core; name a part with patterns.
#
#   bash scripts/mutation.sh            # the working tree as it is (tracked and untracked, not ignored)
#   bash scripts/mutation.sh --head     # the last commit only (ignores edits in progress)
#   bash scripts/mutation.sh 'slvsc_torch.control.omega.*'   # only the mutants matching (fnmatch)
#   JOBS=2 bash scripts/mutation.sh     # mutants in parallel (default 1: one core)
#   KEEP=/tmp/mut bash scripts/mutation.sh   # keep the copy, then: cd /tmp/mut && mutmut show NAME
#
# mutmut runs in a copy of the checkout, so its mutants/ folder never lands in the repository and
# edits made meanwhile do not disturb it. Exits 1 when a mutant survives that the list does not name.
set -euo pipefail
export LC_ALL=C
root="$(cd "$(dirname "$0")/.." && pwd)"
command -v mutmut >/dev/null || { echo "mutmut is not installed: pip install -e '.[mutation]'" >&2; exit 2; }

work="${KEEP:-$(mktemp -d)}"
[[ -n "${KEEP:-}" ]] || trap 'rm -rf "$work"' EXIT
mkdir -p "$work"
cd "$root"
if [[ "${1:-}" == "--head" ]]; then
    shift
    git archive HEAD | tar -x -C "$work"
else
    git ls-files -z --cached --others --exclude-standard | tar --null -T - -cf - | tar -x -C "$work"
fi

cd "$work"
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
mutmut run --max-children "${JOBS:-1}" "$@" >mutmut-run.log 2>&1 || { tail -40 mutmut-run.log >&2; exit 2; }
tail -3 mutmut-run.log
mutmut results | tee mutmut-results.txt
survivors=$(grep ': survived' mutmut-results.txt | sed 's/: survived//; s/^ *//' | sort || true)
known=$(sed -n 's/^| `\([^`]*\)` |.*/\1/p' "$root/docs/mutation.md" | sort)
new=$(comm -23 <(printf '%s\n' "$survivors" | sed '/^$/d') <(printf '%s\n' "$known" | sed '/^$/d'))
if [[ -n "$new" ]]; then
    echo "surviving mutants not explained in docs/mutation.md:" >&2
    printf '  %s\n' $new >&2
    exit 1
fi
echo "every surviving mutant is explained in docs/mutation.md"
