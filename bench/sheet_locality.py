#!/usr/bin/env python3
"""Locality and temporal stability of a burning-sheet run (issue 13; pure Python 3, no numpy).

Usage:
    ./build/simffd run sheet --frames 150 --export-meshes --out /tmp/sheet_try
    python3 bench/sheet_locality.py /tmp/sheet_try [--threshold 0.15] [--json]

Locality (issue 13.4 "measure as the issue does"): at the first frame where
burning_fraction + charred_fraction >= threshold (summary.json per_frame), the mean
displacement from the rest position of the rest vertices within 30% of the rest diagonal
from the lit corner (min x, min y) and of those beyond 60%, both as fractions of the
diagonal. Targets: near >= 0.03, far <= 0.01.

The rest mesh is meshes/frame_0000.obj (the built-in scenes do not deform on frame 0: the
drive needs thresholds the first step does not reach); the script reports frame 0's
max_lift so a reader can check that.

Stability (13.4): per frame t the mean over vertices of |x(t+1) − 2x(t) + x(t−1)| (an
acceleration: a pop is a large one against the mean speed |x(t+1) − x(t)|), both over the
diagonal; the report gives the worst frame's ratio pop/speed and the count of sign changes
of the frame-to-frame change in the summary's tip_lift (a wobble).
"""
import json
import math
import os
import sys


def read_obj(path):
    verts = []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                _, x, y, z = line.split()[:4]
                verts.append((float(x), float(y), float(z)))
    return verts


def mean_disp(rest, cur, idx):
    if not idx:
        return float("nan")
    s = 0.0
    for i in idx:
        a, b = rest[i], cur[i]
        s += math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)
    return s / len(idx)


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    threshold = 0.15
    if "--threshold" in argv:
        threshold = float(argv[argv.index("--threshold") + 1])
        args = [a for a in args if a != argv[argv.index("--threshold") + 1]]
    if not args:
        print(__doc__)
        return 2
    out = args[0]
    summary = json.load(open(os.path.join(out, "summary.json")))
    frames = summary["per_frame"]
    meshes = os.path.join(out, "meshes")
    rest = read_obj(os.path.join(meshes, "frame_0000.obj"))
    xs = [p[0] for p in rest]
    ys = [p[1] for p in rest]
    zs = [p[2] for p in rest]
    diag = math.sqrt((max(xs) - min(xs)) ** 2 + (max(ys) - min(ys)) ** 2 + (max(zs) - min(zs)) ** 2)
    corner = (min(xs), min(ys))
    dist = [math.hypot(p[0] - corner[0], p[1] - corner[1]) / diag for p in rest]
    near = [i for i, d in enumerate(dist) if d <= 0.30]
    far = [i for i, d in enumerate(dist) if d > 0.60]

    frame = next((f["frame"] for f in frames
                  if f["burning_fraction"] + f["charred_fraction"] >= threshold), None)
    result = {"run": out, "diagonal": diag, "threshold": threshold,
              "frame0_max_lift": frames[0].get("max_lift"),
              "near_vertices": len(near), "far_vertices": len(far)}
    if frame is None:
        result["frame"] = None
    else:
        cur = read_obj(os.path.join(meshes, "frame_%04d.obj" % frame))
        result["frame"] = frame
        result["burnt_fraction"] = frames[frame]["burning_fraction"] + frames[frame]["charred_fraction"]
        result["near_mean"] = mean_disp(rest, cur, near) / diag
        result["far_mean"] = mean_disp(rest, cur, far) / diag
        result["all_mean"] = mean_disp(rest, cur, range(len(rest))) / diag
        result["near_ok"] = result["near_mean"] >= 0.03
        result["far_ok"] = result["far_mean"] <= 0.01

    # Temporal stability over every exported frame (every 4th vertex keeps it quick).
    names = sorted(n for n in os.listdir(meshes) if n.endswith(".obj"))
    sample = range(0, len(rest), 4)
    prev2 = prev = None
    worst = {"frame": None, "pop": 0.0, "speed": 0.0, "ratio": 0.0}
    max_pop = 0.0
    for n in names:
        cur = read_obj(os.path.join(meshes, n))
        cur = [cur[i] for i in sample]
        if prev2 is not None:
            acc = spd = 0.0
            for a, b, c in zip(prev2, prev, cur):
                acc += math.sqrt(sum((c[k] - 2 * b[k] + a[k]) ** 2 for k in range(3)))
                spd += math.sqrt(sum((c[k] - b[k]) ** 2 for k in range(3)))
            acc /= len(cur) * diag
            spd /= len(cur) * diag
            max_pop = max(max_pop, acc)
            ratio = acc / spd if spd > 1e-6 else 0.0
            if ratio > worst["ratio"] and acc > 1e-5:
                worst = {"frame": int(n[6:10]) - 1, "pop": acc, "speed": spd, "ratio": ratio}
        prev2, prev = prev, cur
    lift = [f.get("max_lift", 0.0) for f in frames]
    dl = [b - a for a, b in zip(lift, lift[1:])]
    wobble = sum(1 for a, b in zip(dl, dl[1:]) if a * b < 0 and min(abs(a), abs(b)) > 1e-4 * diag)
    result["max_pop"] = max_pop
    result["worst_pop"] = worst
    result["max_lift_wobbles"] = wobble
    result["max_stretch_last"] = frames[-1].get("max_stretch")
    result["inverted_tets_max"] = max(f.get("inverted_tets", 0) for f in frames)

    if "--json" in argv:
        print(json.dumps(result, indent=2))
    else:
        print("run %s: diagonal %.4f, frame %s (burning+charred %.3f)" %
              (out, diag, result["frame"], result.get("burnt_fraction", float("nan"))))
        if frame is not None:
            print("  near (<=30%% diag, %d v): %.4f of diag  [target >= 0.03: %s]" %
                  (len(near), result["near_mean"], "ok" if result["near_ok"] else "MISS"))
            print("  far  (> 60%% diag, %d v): %.4f of diag  [target <= 0.01: %s]" %
                  (len(far), result["far_mean"], "ok" if result["far_ok"] else "MISS"))
        print("  worst pop: %.2e of diag/frame^2 at frame %s (%.2f x the mean speed); "
              "max_lift wobbles %d; last max_stretch %.4f; inverted tets max %d" %
              (max_pop, worst["frame"], worst["ratio"], wobble,
               result["max_stretch_last"] or 0, result["inverted_tets_max"]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
