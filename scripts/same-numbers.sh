#!/usr/bin/env bash
# Checks that two builds of apes compute the same numbers bit for bit on this machine: a refactor
# that moves code (docs/performance.md, "Compile time") must not change where GCC contracts a
# multiply and an add, or anything else a result depends on. Runs stage 1 (smoke, and quick cut to
# 160 episodes) and stage 2 of every method (smoke on sparse-2, a short quick run on
# semi-sparse-4) with each binary, one thread; with a binary built with the Stack domain, also
# stage 1 and stage 2 of every method on Stack (smoke, blocks-4). Then it compares every file the
# runs wrote: result and run files, metrics rows and checkpoints must agree, apart from wall-clock
# fields.
# Usage: scripts/same-numbers.sh APES_A APES_B OUT_DIR        (about 5 minutes per binary)
set -euo pipefail
if [[ $# -ne 3 ]]; then
  echo "usage: $0 APES_A APES_B OUT_DIR" >&2
  exit 2
fi
methods=(apes apes-h20 apes-h10 apes-h1 apes-s apes-no-prior hier-rec-sac rec-sac apes-h1-kl-a apes-h1-flat)
runs() {
  local apes="$1" out="$2"
  mkdir -p "$out"
  run() { OMP_NUM_THREADS=1 "$apes" --threads 1 "$@" > /dev/null 2>&1 || { echo "failed: $apes $*" >&2; exit 1; }; }
  run bc --env corridor --preset smoke --seed 3 --out "$out/bc-smoke"
  run bc --env corridor --preset quick --seed 1 --set episodes=160 --out "$out/bc-quick"
  for m in "${methods[@]}"; do
    run transfer --env corridor --task sparse-2 --method "$m" --from "$out/bc-smoke" --preset smoke \
        --seed 2 --out "$out/smoke-$m"
    run transfer --env corridor --task semi-sparse-4 --method "$m" --from "$out/bc-quick" --preset quick \
        --seed 4 --set env_steps=1800 --set warmup_steps=600 --set eval_every=900 --out "$out/quick-$m"
  done
  if "$apes" transfer --help 2>/dev/null | grep -q "stack: blocks-4"; then
    run bc --env stack --preset smoke --seed 3 --out "$out/stack-bc-smoke"
    for m in "${methods[@]}"; do
      run transfer --env stack --task blocks-4 --method "$m" --from "$out/stack-bc-smoke" --preset smoke \
          --seed 2 --out "$out/stack-smoke-$m"
    done
  fi
}
runs "$1" "$3/a"
runs "$2" "$3/b"
# The files are compared as tools/fingerprint.py hashes them: JSON without its wall-clock and path
# fields, metrics.csv without its seconds column, the state's manifest (which hashes the wall
# clock) left out.
/usr/bin/python3 - "$3/a" "$3/b" "$(cd "$(dirname "${BASH_SOURCE[0]}")/../tools" && pwd)" <<'PY'
import sys
sys.path.insert(0, sys.argv[3])
from fingerprint import hashes
a, b = hashes(sys.argv[1]), hashes(sys.argv[2])
differ = 0
for rel in sorted(set(a) | set(b)):
    if rel not in b:
        print("only in A:", rel); differ += 1
    elif rel not in a:
        print("only in B:", rel); differ += 1
    elif a[rel] != b[rel]:
        print("differs:", rel); differ += 1
print(f"{len(set(a) | set(b))} files compared, {differ} differ")
sys.exit(1 if differ else 0)
PY
