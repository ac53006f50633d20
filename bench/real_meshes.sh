#!/usr/bin/env bash
# Burns third-party meshes (Debian's assimp-testmodels) as matches, the issue-11 check:
#   bench/real_meshes.sh BUILD_DIR OUT_DIR
# For each mesh: simffd run --mesh FILE --model match --frames 48 --verify --export-meshes,
# then one line: ignited, peak burning+charred, worst inverted tets, worst stretch, verify,
# final max displacement (fraction of the diagonal), tip angle.
set -euo pipefail
build="${1:-build}" out="${2:-/tmp/simffd_real_meshes}"
models=/usr/share/assimp/models
mkdir -p "$out"
for f in OBJ/spider.obj OBJ/WusonOBJ.obj PLY/Wuson.ply STL/Spider_binary.stl OFF/Wuson.off \
         Collada/duck.dae glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb; do
    [ -f "$models/$f" ] || { echo "skip $f (not installed)"; continue; }
    name="$(basename "$f" | tr . _)"
    rc=0
    "$build/simffd" run --mesh "$models/$f" --model match --frames 48 --verify --export-meshes -q \
        --out "$out/$name" 2> "$out/$name.log" || rc=$?
    python3 - "$out/$name/summary.json" "$name" "$rc" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); pf = s["per_frame"]
print(f"{sys.argv[2]:28s} exit {sys.argv[3]} ignited {s['ignited']!s:5s} "
      f"burnt {max(p['burning_fraction'] + p['charred_fraction'] for p in pf):.2f} "
      f"inverted {s['inverted_tets']['max']} stretch {s['worst_stretch']:.4f} "
      f"verify {s['verify']['passed']} ({max(s['verify']['max_error'].values()):.1e}) "
      f"moved {s['final']['max_displacement']:.3f} tip {s['final']['tip_angle_deg']:.1f}")
PY
done
