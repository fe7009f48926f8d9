#!/usr/bin/env bash
# Benchmark of the paper's examples at full resolution (836,381 cells of
# 3 cm, 640 x 480 images), end to end: `cellc solve` on A (depth and
# presence), B and C, one at a time, under the consistent model
# (scenarios/paper/) and the paper's (scenarios/paper/literal/), printing
# s*, J*, iterations, evaluations, wall time and peak resident memory
# (GNU time). Targets: A <= 15 s, B <= 60 s, C <= 3 min, peak <= 2 GiB.
#
# Usage: benches/paper.sh [OUT_DIR] [SCENARIO...]
#   SCENARIO is a file stem under scenarios/paper/, `literal/NAME` for the
#   paper's model (default: all eight).
#   (build first: cargo build --release; CELLC overrides the binary)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
cellc="${CELLC:-${CARGO_TARGET_DIR:-$here/target}/release/cellc}"
out="${1:-$here/target/paper-bench}"
shift || true
mkdir -p "$out"
scenarios=("$@")
if [ ${#scenarios[@]} -eq 0 ]; then
    for name in a-depth a-presence b-two-sensors c-three-sensors; do
        scenarios+=("$name" "literal/$name")
    done
fi
printf '%-24s %10s %6s %6s %9s %9s  %s\n' scenario J* iters evals wall_s peak_MiB 's*'
for name in "${scenarios[@]}"; do
    file="$here/scenarios/paper/$name.cell"
    stem="${name//\//_}"
    /usr/bin/time -f '%e %M' -o "$out/$stem.time" \
        "$cellc" solve "$file" --json --out "$out/$stem.json" >/dev/null 2>"$out/$stem.log"
    read -r wall_s peak_kib <"$out/$stem.time"
    python3 - "$out/$stem.json" "$name" "$wall_s" "$peak_kib" <<'PY'
import json, sys
doc = json.load(open(sys.argv[1]))
name, wall, peak = sys.argv[2], float(sys.argv[3]), int(sys.argv[4])
s = ", ".join(f"{k}={v:.4f}" for k, v in doc["s_star"].items())
print(f"{name:<24} {doc['J_star']:10.4e} {doc['iterations']:6d} {doc['evaluations']:6d} "
      f"{wall:9.1f} {peak / 1024:9.0f}  {s}")
PY
done
