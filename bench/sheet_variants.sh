#!/usr/bin/env bash
# Issue 13: run the burning sheet with each sheet model and measure locality and stability.
#   bench/sheet_variants.sh [BUILD_DIR] [OUT_ROOT]
# For each variant (literal, hinge, springs) it writes OUT_ROOT/<variant>.json (the built-in
# sheet scene with the variant's deformer.sheet fields), runs
#   simffd run <variant>.json --frames 150 --export-meshes --out OUT_ROOT/<variant>
# and prints bench/sheet_locality.py's report; the contact sheets are copied to
# /tmp/sheet_<variant>.png.
set -euo pipefail
build=${1:-build}
root=${2:-/tmp/sheet_variants}
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$root"
"$build/simffd" scene sheet > "$root/base.json"
variant() {  # name key=value...
    local name=$1; shift
    python3 - "$root/base.json" "$root/$name.json" "$@" <<'PY'
import json, sys
scene = json.load(open(sys.argv[1]))
for kv in sys.argv[3:]:
    k, v = kv.split("=", 1)
    try:
        v = json.loads(v)
    except ValueError:
        pass
    scene["deformer"]["sheet"][k] = v
json.dump(scene, open(sys.argv[2], "w"), indent=1)
PY
    "$build/simffd" run "$root/$name.json" --frames 150 --export-meshes --out "$root/$name" -q
    cp "$root/$name/contact_sheet.png" "/tmp/sheet_$name.png"
    echo "== $name: $*"
    python3 "$here/sheet_locality.py" "$root/$name"
}
# literal: eq. 4–6 as printed with the previous built-in scene's values (the library defaults,
# folds clamped at 0.15); hinge: the built-in scene as it is; springs: the spring model.
variant literal method=fold fold_mode=literal axis_policy=alternate lift=0.6 max_fold=0.15 falloff=1.5707963 alpha=0.0004 beta=0.5
variant hinge method=fold fold_mode=hinge
variant springs method=springs contraction=2 spring_iterations=512
