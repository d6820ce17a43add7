"""paw4d.evaluate and paw4d.check_prediction: paw4d-eval from Python."""
import json
import os
from typing import Any, Dict, Iterable, List, Optional, Union

from . import _paw4d

PathLike = Union[str, "os.PathLike[str]"]


def _path_of(pred: Any) -> str:
    # A PredictionWriter (closed) stands for its directory.
    path = getattr(pred, "path", pred)
    return os.fspath(path)


def evaluate(pred: Any, gt: Optional[PathLike] = None, *, split: str = "eval", sequences: Optional[Iterable[str]] = None,
             align: str = "auto", world_align: str = "auto", align_frames: int = 10, traj_align: str = "sim3",
             samples: int = 10000, seed: int = 0,
             voxel_rel: float = 1.0 / 128.0, voxel_size: float = 0.0, allow_missing: bool = False,
             threads: int = 0, per_frame_csv: Optional[PathLike] = None) -> Dict[str, Any]:
    """Scores a prediction directory against a dataset exactly as ``paw4d-eval`` does.

    Returns results.json (docs/formats/results.md) as a dict: the same JSON text the command
    writes, parsed by Python's json module, so every number equals the CLI's to the last digit
    (metrics that are undefined are None, JSON null). Per-metric units are listed in
    ``result["metrics"]``: chamfer / chamfer_acc / chamfer_comp / traj_* in metres, chamfer_sq in
    m^2, pa_mpjpe / pa_mpvpe / w_mpjpe / wa_mpjpe in millimetres, psnr in dB, jitter in m/s^3, rte in %,
    accel_error in m/s^2, paw_sliding in m/s, IoU / SSIM / F-score
    unitless; ``result["summary"]["sequence_mean"]`` holds the headline numbers.

    Args:
      pred: prediction directory (docs/formats/prediction.md) or a closed PredictionWriter.
      gt: dataset directory (docs/formats/dataset.md); None = the dataset the prediction manifest
        records (its SHA-256 checked), else $PAW4D_DATASET (CLI without --gt).
      split: sequences to score, "eval" | "ablation" | "all" (CLI --split).
      sequences: only these sequence names (CLI --sequence); default the whole split.
      align: 3D alignment before IoU3D / Chamfer: "auto" (none for world-frame metric predictions,
        icp otherwise) | "none" | "icp" | "se3" | "sim3" (CLI --align).
      world_align: one Sim(3) per sequence from the prediction's world to GT's: "auto" | "none" |
        "cameras" | "trajectory" | "first-frames" (CLI --world-align; docs/metrics.md).
      align_frames: frames k of world_align "first-frames" (--align-frames).
      traj_align: trajectory alignment (evo-style Umeyama) "none" | "se3" | "sim3" (--traj-align).
      samples: surface samples per mesh for Chamfer / F-score / ICP, 100..10,000,000 (--samples).
      seed: seed of the surface sampling (--seed).
      voxel_rel: IoU3D voxel size relative to the GT bounding-box diagonal, (0, 0.5] (--voxel-rel).
      voxel_size: IoU3D voxel size in metres; > 0 overrides voxel_rel (--voxel-size).
      allow_missing: score the frames that exist and report coverage instead of failing.
      threads: worker threads, 0 = all cores; the results do not depend on it (--threads).
      per_frame_csv: also write the per-frame CSV there (--per-frame), atomically.

    Raises:
      paw4d.IoError, paw4d.FormatError, paw4d.InvalidValueError, paw4d.UsageError with the
      toolkit's one-line message (file, problem, what to do); TypeError for an unknown option.
    The GIL is released while scoring.
    """
    options = _paw4d._EvalOptions()
    options.pred_dir = _path_of(pred)
    options.gt_dir = "" if gt is None else os.fspath(gt)
    options.split = split
    options.sequences = [str(s) for s in (sequences or [])]
    options.align = align
    options.world_align = world_align
    options.align_frames = int(align_frames)
    options.traj_align = traj_align
    options.samples = int(samples)
    options.seed = int(seed)
    options.voxel_rel = float(voxel_rel)
    options.voxel_size = float(voxel_size)
    options.allow_missing = bool(allow_missing)
    options.threads = int(threads)
    text, csv = _paw4d._evaluate(options, per_frame_csv is not None)
    if per_frame_csv is not None:
        _write_text_atomic(os.fspath(per_frame_csv), csv)
    return json.loads(text)


def check_prediction(pred: Any, gt: Optional[PathLike] = None) -> List[str]:
    """Validates a prediction directory as ``paw4d-eval check`` does.

    Returns every problem found, one line each (an empty list means valid). With ``gt`` (a
    dataset directory) also checks frame counts and image sizes against the dataset.
    """
    return _paw4d._check_prediction(_path_of(pred), None if gt is None else os.fspath(gt))


def _write_text_atomic(path: str, text: str) -> None:
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)
