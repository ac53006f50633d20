#!/usr/bin/env bash
# Burns third-party meshes as matches, the issue-11 check:
#   bench/real_meshes.sh BUILD_DIR OUT_DIR
# Meshes: Debian's assimp-testmodels (/usr/share/assimp/models) and, where present, the
# meshes of CGAL's demo data (Debian's libcgal-demo ships them as
# /usr/share/doc/libcgal-demo/data.tar.gz; SIMFFD_CGAL_DATA may name that tarball or an
# extracted copy holding data/meshes/). A mesh that is not installed is skipped.
# For each mesh: simffd run --mesh FILE --model match --frames 48 --verify --export-meshes,
# then one line: ignited, peak burning+charred, worst inverted tets, worst stretch, verify,
# final max displacement (fraction of the diagonal), tip angle.
set -euo pipefail
build="${1:-build}" out="${2:-/tmp/simffd_real_meshes}"
models=/usr/share/assimp/models
cgal="${SIMFFD_CGAL_DATA:-/usr/share/doc/libcgal-demo/data.tar.gz}"
mkdir -p "$out"
meshes=()
for f in OBJ/spider.obj OBJ/WusonOBJ.obj PLY/Wuson.ply STL/Spider_binary.stl OFF/Wuson.off \
         Collada/duck.dae glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb; do
    meshes+=("$models/$f")
done
# Long-ish scanned and modelled objects from CGAL's data (a bone, animals, a dragon).
cgal_meshes=(femur diplodocus elephant camel armadillo ChineseDragon-10kv)
if [ -f "$cgal" ]; then
    mkdir -p "$out/cgal"
    members=()
    for m in "${cgal_meshes[@]}"; do members+=("data/meshes/$m.off"); done
    tar xzf "$cgal" -C "$out/cgal" "${members[@]}" 2>/dev/null || true
    cgal="$out/cgal"
fi
for m in "${cgal_meshes[@]}"; do meshes+=("$cgal/data/meshes/$m.off"); done
for path in "${meshes[@]}"; do
    [ -f "$path" ] || { echo "skip $path (not installed)"; continue; }
    name="$(basename "$path" | tr . _)"
    rc=0
    "$build/simffd" run --mesh "$path" --model match --frames 48 --verify --export-meshes -q \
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
