"""Where a sample's whole-frame image error lies: by region and as noise or bias
(docs/accuracy.md, "Where the remaining image error is").

Run with a bpy environment from the repository root:
    .venv/bin/python docs/scripts/error_sources.py sample_blends/crowd.blend OUT_DIR
        [--models paper] [--aa 4] [--render-samples 1] [--point-lights] [--spp 16,64,256]

Runs ``compare`` (160x120, truth 512 spp, the settings given; its outputs into OUT_DIR) and
keeps each contender's final image. For each it prints, against the truth image:

- the whole-frame image RMSE, as compare reports it (over the mean truth value);
- per region, its pixels, its share of the frame's squared error and its RMSE: ``receivers``
  (compare's receiver pixels), ``casters`` (the casters' own pixels, Object Index eroded by
  one pixel, as compare's ``image RMSE casters``), ``edges and rest`` (every other pixel: the
  casters' one-pixel rims, the background, unlit floor);
- ``4x4 mean``: the RMSE of the difference averaged over 4x4 pixel blocks (whole blocks of
  one region only). Noise falls about 4x under that mean, a bias does not: the ratio of the
  two columns says which the error is.

Also writes OUT_DIR/error_sources.png: the signed error of each contender (red: darker than
the truth, white: none, full colour at ERR_SCALE) beside the truth and the two masks.
"""

import argparse
import sys
from pathlib import Path

import numpy as np
from addon_session import load_addon  # the folder of this script

ERR_SCALE = 0.1  # the pictures' colour range of the signed error (linear RGB mean)


def _blocks(a: np.ndarray, k: int = 4) -> np.ndarray:
    h, w = a.shape[0] // k * k, a.shape[1] // k * k
    return a[:h, :w].reshape(h // k, k, w // k, k, *a.shape[2:]).mean(axis=(1, 3))


def regions(casters, receivers) -> dict:
    """{name: (H, W) bool} of the three regions (module docstring)."""
    return {"receivers": receivers, "casters": casters, "edges and rest": ~(casters | receivers)}


def error_rows(image, truth_image, masks) -> list[dict]:
    """Per region: pixels, share of the frame's squared error, RMSE and 4x4-mean RMSE (both
    over the truth's mean pixel value)."""
    diff = image[..., :3] - truth_image[..., :3]
    mean = float(truth_image[..., :3].mean())
    total = float((diff ** 2).sum())
    rows = []
    for name, mask in masks.items():
        sq = float((diff[mask] ** 2).sum())
        whole = _blocks(mask.astype(np.float64)) == 1.0
        blurred = _blocks(np.where(mask[..., None], diff, 0.0))[whole]
        rows.append({"region": name, "pixels": int(mask.sum()),
                     "share": sq / total if total > 0 else 0.0,
                     "rmse": np.sqrt(sq / max(1, mask.sum() * 3)) / mean,
                     "block_rmse": (np.sqrt(float((blurred ** 2).mean())) / mean
                                    if blurred.size else float("nan"))})
    return rows


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("blend")
    ap.add_argument("out")
    ap.add_argument("--models", default="physical")
    ap.add_argument("--aa", default="4")
    ap.add_argument("--render-samples", default="1")
    ap.add_argument("--point-lights", action="store_true")
    ap.add_argument("--spp", default="16,64,256")
    args = ap.parse_args()
    load_addon("softshadow-error-sources-")
    from softshadow.operators.compare import contenders, pipeline

    kept = {}
    measured_row = contenders.measured_row

    def keeping(method, setting, seconds, truth, density, image, **extra):
        kept[f"{method} {setting}"] = np.asarray(image)
        kept["truth"] = (np.asarray(truth.image), np.asarray(truth.casters),
                         np.asarray(truth.receiver))
        return measured_row(method, setting, seconds, truth, density, image, **extra)

    contenders.measured_row = keeping
    ints = lambda text: tuple(int(v) for v in text.split(","))  # noqa: E731
    pipeline.compare_scene(args.blend, args.out, spp=ints(args.spp),
                           models=tuple(args.models.split(",")), reference_spp=512,
                           resolution=(160, 120), aa=ints(args.aa),
                           render_samples=ints(args.render_samples),
                           point_lights=(True,) if args.point_lights else (False,), quiet=True,
                           log=lambda line: None)
    truth, casters, receivers = kept.pop("truth")
    masks = regions(casters, receivers)
    mean = float(truth[..., :3].mean())
    print(f"{Path(args.blend).name}: 160x120, truth 512 spp; regions: "
          + ", ".join(f"{k} {int(v.sum())} px" for k, v in masks.items()))
    print("| contender | image RMSE | region | share of squared error | RMSE | 4x4 mean RMSE |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name, image in kept.items():
        whole = np.sqrt(float(((image[..., :3] - truth[..., :3]) ** 2).mean())) / mean
        for row in error_rows(image, truth, masks):
            print(f"| {name} | {whole:.4f} | {row['region']} | {row['share']:.0%} | "
                  f"{row['rmse']:.4f} | {row['block_rmse']:.4f} |")
    _picture(Path(args.out) / "error_sources.png", kept, truth, masks)
    return 0


def _picture(path, kept, truth, masks):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(kept)
    fig, axes = plt.subplots(2, max(3, len(names)), figsize=(3.2 * max(3, len(names)), 5.2))
    for ax in axes.ravel():
        ax.axis("off")
    for ax, name in zip(axes[0], names, strict=False):
        err = (kept[name][..., :3] - truth[..., :3]).mean(axis=-1)
        ax.imshow(err, cmap="RdBu", vmin=-ERR_SCALE, vmax=ERR_SCALE)
        ax.set_title(f"{name}: error, +-{ERR_SCALE}", fontsize=8)
    axes[1, 0].imshow(np.clip(truth[..., :3], 0, 1))
    axes[1, 0].set_title("truth", fontsize=8)
    for ax, key in zip(axes[1, 1:], ("casters", "receivers"), strict=False):
        ax.imshow(masks[key], cmap="gray")
        ax.set_title(f"{key} mask", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=72)


if __name__ == "__main__":
    sys.exit(main())
