#!/usr/bin/env python3
"""Inpainting comparison: orgmesh's `inpaint` and `interpolate` void policies against
scikit-image's `inpaint_biharmonic` on the same punched holes.

Reads what `cargo test --release --test inpaint` wrote under target/inpaint-cmp/ (per scan and
pattern: the masked matrix with NaN voids, the truth, the hole mask and both orgmesh fills; and
manifest.json), runs skimage on every masked matrix, and prints and writes
target/inpaint-cmp/table.md (mean abs, RMS and max error on the punched samples, per scan,
pattern and method), plus figures (PNG) of one pattern per scan.

skimage is used as a typical user would: the whole matrix, all voids as the mask, no seam wrap
(the columns of a full turn are an ordinary image's columns), unit pixel spacing, and
`split_into_regions=True` (each void solved on its own, the same as one solve since the
biharmonic stencil couples only voids within two pixels; it only saves time). All-void rows at
the bottom and top are cropped first, as orgmesh's void stage trims them.

Usage: verify/inpaint-compare (builds and runs the Rust side first), or
       python verify/inpaint_compare.py [DIR] [--figures]
"""
import json
import sys
import time
from pathlib import Path

import numpy as np
from skimage.restoration import inpaint_biharmonic

ROOT = Path(__file__).resolve().parent.parent


def errors(fill, truth, hole):
    e = np.abs(fill[hole] - truth[hole])
    return float(e.mean()), float(np.sqrt((e * e).mean())), float(e.max())


def skimage_fill(masked):
    rows = np.flatnonzero((~np.isnan(masked)).any(axis=1))
    lo, hi = rows.min(), rows.max() + 1
    sub = masked[lo:hi]
    mask = np.isnan(sub)
    out = np.full(masked.shape, np.nan)
    out[lo:hi] = inpaint_biharmonic(np.where(mask, 0.0, sub), mask, split_into_regions=True)
    return out


def figure(path, truth, masked, fills, hole, box):
    """Side by side: truth, masked, then each fill, cropped to `box`; error maps below."""
    from PIL import Image

    i0, i1, j0, j1 = box
    cols = truth.shape[1]
    jj = np.arange(j0, j1) % cols
    crop = lambda a: a[i0:i1][:, jj][::-1]
    t = crop(truth)
    lo, hi = np.nanpercentile(t, 1), np.nanpercentile(t, 99)
    grey = lambda a: np.where(np.isnan(a), 0, np.clip((a - lo) / (hi - lo) * 255, 0, 255)).astype(np.uint8)
    h = crop(hole.astype(float)) > 0
    tiles = [grey(t), grey(crop(masked))] + [grey(crop(f)) for f in fills]
    emax = max(np.nanmax(np.abs(crop(f) - t)[h]) for f in fills)
    err = [np.zeros_like(tiles[0]), np.where(h, 255, 0).astype(np.uint8)] + [np.where(h, np.clip(np.abs(crop(f) - t) / emax * 255, 0, 255), 0).astype(np.uint8) for f in fills]
    top = np.concatenate([np.pad(x, 2) for x in tiles], axis=1)
    bot = np.concatenate([np.pad(x, 2) for x in err], axis=1)
    img = np.concatenate([top, bot], axis=0)
    scale = max(1, 600 // img.shape[1] + 1)
    Image.fromarray(img).resize((img.shape[1] * scale, img.shape[0] * scale), Image.NEAREST).save(path)


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    d = Path(args[0]) if args else ROOT / "target" / "inpaint-cmp"
    manifest = json.loads((d / "manifest.json").read_text())
    methods = ["interpolate", "skimage", "inpaint"]
    lines = ["| scan | pattern | holes | samples | method | mean abs | RMS | max |", "|---|---|---|---|---|---|---|---|"]
    totals = {}
    fails = []
    for scan in manifest:
        units = scan["units"]
        for p in scan["patterns"]:
            stem = p["stem"]
            load = lambda k: np.load(d / f"{stem}-{k}.npy")
            truth, masked, hole = load("truth"), load("masked"), load("holes") > 0.5
            t = time.time()
            sk = skimage_fill(masked)
            p["seconds"]["skimage"] = time.time() - t
            fills = {"interpolate": load("interpolate"), "skimage": sk, "inpaint": load("inpaint")}
            np.save(d / f"{stem}-skimage.npy", sk)
            res = {m: errors(fills[m], truth, hole) for m in methods}
            p["skimage"] = dict(zip(["mean", "rms", "max"], res["skimage"]))
            for m in methods:
                mean, rms, mx = res[m]
                lines.append(f"| {scan['scan']} | {p['pattern']} | {p['holes']} | {p['samples']} | {m} | {mean:.4g} {units} | {rms:.4g} | {mx:.4g} |")
                totals.setdefault((scan["scan"], m), []).append(mean)
            best = min(methods, key=lambda m: res[m][0])
            if best != "inpaint":
                fails.append(f"{scan['scan']} {p['pattern']}: {best} has the lowest mean abs error")
            if res["inpaint"][1] > res["interpolate"][1]:
                fails.append(f"{scan['scan']} {p['pattern']}: inpaint RMS above interpolate's")
            if "--figures" in sys.argv and p["pattern"] in ("radii 3-12", "seam r=4-12"):
                ii, jj = np.nonzero(hole)
                cols = truth.shape[1]
                if p["pattern"].startswith("seam"):
                    jc = np.where(jj > cols // 2, jj - cols, jj)
                    box = (max(ii.min() - 6, 0), ii.max() + 7, jc.min() - 6, jc.max() + 7)
                else:
                    box = (max(ii.min() - 6, 0), ii.max() + 7, jj.min() - 6, jj.max() + 7)
                figure(d / f"{stem}.png", truth, masked, [fills[m] for m in methods], hole, box)
    lines.append("")
    lines.append("| scan | method | mean of the patterns' mean abs errors |")
    lines.append("|---|---|---|")
    for (s, m), v in totals.items():
        lines.append(f"| {s} | {m} | {np.mean(v):.4g} |")
    table = "\n".join(lines)
    print(table)
    (d / "table.md").write_text(table + "\n")
    (d / "manifest-with-skimage.json").write_text(json.dumps(manifest, indent=1))
    print()
    if fails:
        print("inpaint_compare: " + "; ".join(fails))
    print(f"inpaint_compare: {sum(len(s['patterns']) for s in manifest) - len(set(f.split(':')[0] for f in fails))} passed, {len(set(f.split(':')[0] for f in fails))} failed")
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
