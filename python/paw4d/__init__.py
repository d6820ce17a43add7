"""PAW4D from Python: read the benchmark, write predictions, score them, use the metrics.

Units everywhere: metres, seconds, radians, pixels; images uint8 RGB; world frame right-handed,
Z up; cameras OpenCV (x right, y down, z forward), ``world_from_camera`` = camera-to-world.

Reading
    Dataset(path)                   the dataset directory: sequences with rgb/mask/depth/mesh/
                                    cameras/joints/meta, read lazily (paw4d.torch: PyTorch datasets)
    read_mesh, read_image, read_mask, read_depth, read_exr, read_cameras   the toolkit's own readers
Writing
    PredictionWriter(path, ...)     a prediction directory, validated on close like ``paw4d-eval check``
    write_mesh, write_png, write_depth, write_exr, write_cameras
Scoring
    evaluate(pred, gt, **options)   paw4d-eval: results.json as a dict (identical numbers)
    check_prediction(pred, gt)      paw4d-eval check: the list of problems
Metric kernels on numpy arrays (the GIL is released while they run; set_num_threads limits them)
    chamfer [m], fscore, sample_surface [m], iou3d, iou, psnr [dB], ssim, ms_ssim, gmsd,
    umeyama, pa_mpjpe [mm], trajectory_errors [m], rasterize
Errors
    Error (base; str = the toolkit's one-line message), IoError (also OSError), FormatError,
    InvalidValueError, UsageError (also ValueError), InternalError
"""
from ._paw4d import (  # noqa: F401  (re-exported API)
    Error, FormatError, InternalError, InvalidValueError, IoError, UsageError,
    __version__, chamfer, fscore, fscore_thresholds, format_versions, get_num_threads, git_hash, gmsd, iou,
    iou3d, ms_ssim, pa_mpjpe, psnr, rasterize, read_cameras, read_depth, read_exr, read_image, read_mask, read_mesh,
    sample_surface, set_num_threads, ssim, trajectory_errors, umeyama, write_cameras, write_depth, write_exr,
    write_mesh,
    write_png,
)
from .dataset import Cameras, Dataset, Sequence  # noqa: F401
from .evaluation import check_prediction, evaluate  # noqa: F401
from .writer import PredictionWriter  # noqa: F401

__all__ = [
    "Cameras", "Dataset", "Error", "FormatError", "InternalError", "InvalidValueError", "IoError",
    "PredictionWriter", "Sequence", "UsageError", "chamfer", "check_prediction", "evaluate", "fscore",
    "fscore_thresholds", "format_versions", "get_num_threads", "git_hash", "gmsd", "iou", "iou3d", "ms_ssim",
    "pa_mpjpe", "psnr", "rasterize", "read_cameras", "read_depth", "read_exr", "read_image", "read_mask", "read_mesh",
    "sample_surface", "set_num_threads", "ssim", "trajectory_errors", "umeyama", "write_cameras", "write_depth", "write_exr",
    "write_mesh", "write_png",
]
