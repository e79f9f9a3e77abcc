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
/usr/bin/python3 - "$3/a" "$3/b" <<'PY'
import json, os, sys
a, b = sys.argv[1], sys.argv[2]
wall = {"train_seconds", "wall_seconds", "from", "out", "command"}  # clock and paths

def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if k not in wall}
    if isinstance(x, list):
        return [strip(v) for v in x]
    return x

differ = compared = 0
for root, _, files in os.walk(a):
    for f in sorted(files):
        p = os.path.join(root, f)
        rel = os.path.relpath(p, a)
        q = os.path.join(b, rel)
        if f == "manifest.json" and "/state" in root:
            continue  # holds the checksum of the saved state, which holds the wall clock
        if not os.path.exists(q):
            print("only in A:", rel); differ += 1; continue
        x, y = open(p, "rb").read(), open(q, "rb").read()
        if f.endswith(".json"):
            same = strip(json.loads(x)) == strip(json.loads(y))
        elif f == "metrics.csv":  # the 4th column is seconds
            cut = lambda t: [r[:3] + r[4:] for r in (l.split(",") for l in t.decode().splitlines())]
            same = cut(x) == cut(y)
        else:
            same = x == y
        compared += 1
        if not same:
            print("differs:", rel); differ += 1
print(f"{compared} files compared, {differ} differ")
sys.exit(1 if differ else 0)
PY
