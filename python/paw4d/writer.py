"""paw4d.PredictionWriter: writes a prediction directory (docs/formats/prediction.md) from numpy.

Files go into ``<path>.partial/`` and the folder is renamed to ``<path>`` only after close()
has validated it with the checks of ``paw4d-eval check``: an interrupted or invalid run never
leaves a directory that paw4d-eval would trust.
"""
import hashlib
import json
import os
import shutil
from typing import Any, Dict, List, Optional, Sequence as Seq, Tuple, Union

import numpy as np

from . import _paw4d

PathLike = Union[str, "os.PathLike[str]"]

_MESH_FRAMES = ("world", "camera")
_APPEARANCES = ("renders", "vertex_colors", "none")
_JOINT_LAYOUTS = (None, "smal35", "custom")
_TRAJECTORY_POINTS = ("root_joint", "centroid")


class PredictionWriter:
    """Writes a valid paw4d.prediction directory; use as a context manager or call close().

    Args:
      path: the prediction directory to create (must not exist unless overwrite=True).
      method: name shown in results and leaderboards.
      mesh_frame: "world" (vertices in the dataset's world frame, metres) or "camera" (OpenCV
        camera coordinates of each frame's camera).
      uses_gt_cameras: whether the method saw the GT cameras. A world-frame prediction with
        uses_gt_cameras=False lives in its own world and needs set_cameras() for every sequence
        (protocol 1.1: close() refuses it otherwise, as paw4d-eval does).
      uses_gt_masks, uses_gt_depth: whether the method used the GT masks / depth (format 1.1;
        None = not stated: not written, reported as null in results).
      places_in_world: whether the method places the animal in a world (format 1.1): False for
        single-image methods (trajectory and world metrics are then null); None = not written
        (paw4d-eval infers it: true for world-frame meshes, own cameras or a trajectory).
      appearance: "renders" (add_render), "vertex_colors" (add_mesh colors) or "none".
      method_version: free text ("" if unknown).
      scale_free: True when metric scale/placement is not recovered (default: mesh_frame == "camera").
      vertex_correspondence: "gt" when mesh vertex i is GT vertex i (enables PA-MPVPE), else "none".
      joint_layout: with set_joints: "smal35" (J = 35, the dataset's order) or "custom" (+ joint_map).
      joint_map: for "custom": [(pred_index, gt_index), ...]; the pair with gt_index 0 is the root.
      trajectory_point: with set_trajectory: "root_joint" or "centroid" (the GT point compared with).
      options: JSON-serialisable dict stored as the manifest's "options" (how it was produced).
      gt: dataset directory the prediction is made for; recorded in the manifest ("dataset": path
        and SHA-256 of its manifest.json, so paw4d-eval finds it without --gt), and close() also
        checks frame counts, image sizes and the eval split's sequences against it.
      overwrite: replace an existing directory at `path` (only once the new one is valid).
    """

    def __init__(self, path: PathLike, *, method: str, mesh_frame: str, uses_gt_cameras: bool = False,
                 uses_gt_masks: Optional[bool] = None, uses_gt_depth: Optional[bool] = None,
                 places_in_world: Optional[bool] = None, appearance: str = "none", method_version: str = "", scale_free: Optional[bool] = None,
                 vertex_correspondence: str = "none", joint_layout: Optional[str] = None,
                 joint_map: Optional[Seq[Tuple[int, int]]] = None, trajectory_point: str = "root_joint",
                 options: Optional[Dict[str, Any]] = None, gt: Optional[PathLike] = None, overwrite: bool = False):
        self.path = os.fspath(path)
        _require(bool(method), "method: must be a non-empty name")
        _require(mesh_frame in _MESH_FRAMES, f"mesh_frame {mesh_frame!r}: use 'world' or 'camera'")
        _require(appearance in _APPEARANCES, f"appearance {appearance!r}: use 'renders', 'vertex_colors' or 'none'")
        _require(vertex_correspondence in ("none", "gt"), "vertex_correspondence: use 'none' or 'gt'")
        _require(joint_layout in _JOINT_LAYOUTS, f"joint_layout {joint_layout!r}: use 'smal35' or 'custom'")
        _require((joint_layout == "custom") == (joint_map is not None),
                 "joint_map: give it exactly when joint_layout is 'custom'")
        _require(trajectory_point in _TRAJECTORY_POINTS, "trajectory_point: use 'root_joint' or 'centroid'")
        if os.path.exists(self.path) and not overwrite:
            raise _paw4d.IoError(f"{self.path}: already exists (pass overwrite=True or choose another path)")
        self._fields: Dict[str, Any] = {
            "method": str(method), "method_version": str(method_version), "mesh_frame": mesh_frame,
            "uses_gt_cameras": bool(uses_gt_cameras), "uses_gt_masks": _optional_bool(uses_gt_masks),
            "uses_gt_depth": _optional_bool(uses_gt_depth), "appearance": appearance,
            "vertex_correspondence": vertex_correspondence,
        }
        if places_in_world is not None:
            self._fields["places_in_world"] = bool(places_in_world)
        if scale_free is not None:
            self._fields["scale_free"] = bool(scale_free)
        if joint_layout is not None:
            self._fields["joint_layout"] = joint_layout
        if joint_map is not None:
            self._fields["joint_map"] = [[int(p), int(g)] for p, g in joint_map]
        self._trajectory_point = trajectory_point
        self._options = json.dumps(options or {})
        self._gt = None if gt is None else os.fspath(gt)
        if self._gt is not None:
            self._fields["dataset"] = _dataset_record(self._gt)
        self._tmp = self.path + ".partial"
        self._sequences: List[str] = []
        self._has_trajectory = False
        self.closed = False
        shutil.rmtree(self._tmp, ignore_errors=True)  # leftovers of an interrupted run
        os.makedirs(self._tmp)

    # -- per-frame and per-sequence content -------------------------------------------------
    def add_mesh(self, sequence: str, frame: int, vertices: np.ndarray, faces: np.ndarray,
                 colors: Optional[np.ndarray] = None) -> None:
        """Mesh of one frame: vertices (V, 3) metres in `mesh_frame`, faces (F, 3) 0-based ints,
        colors optional (V, 3) RGB in [0, 1] (for appearance="vertex_colors"). Written as binary PLY."""
        _paw4d.write_mesh(self._file(sequence, "mesh", frame, ".ply"), vertices, faces, colors)

    def add_render(self, sequence: str, frame: int, image: np.ndarray) -> None:
        """Render of one frame at the GT image size: (H, W, 4) uint8 RGBA (alpha >= 128 = prediction) or (H, W, 3) RGB."""
        _paw4d.write_png(self._file(sequence, "render", frame, ".png"), image)

    def set_cameras(self, sequence: str, K: np.ndarray, world_from_camera: np.ndarray, width: int, height: int) -> None:
        """The method's own cameras: K (T, 3, 3) pixels, world_from_camera (T, 4, 4) rigid (OpenCV axes, metres),
        image size width x height pixels (must equal the dataset's)."""
        _paw4d.write_cameras(self._sequence_file(sequence, "cameras.json"), K, world_from_camera, width, height)

    def set_joints(self, sequence: str, joints: np.ndarray) -> None:
        """Joints (T, J, 3) in metres, same frame as the meshes; needs joint_layout."""
        _require(self._fields.get("joint_layout") is not None, "set_joints: pass joint_layout= to PredictionWriter")
        joints = _finite_array(joints, "joints", ndim=3)
        np.save(self._sequence_file(sequence, "joints.npy"), joints)

    def set_trajectory(self, sequence: str, positions: np.ndarray) -> None:
        """World root positions (T, 3) in metres (compared with the GT point `trajectory_point`)."""
        positions = _finite_array(positions, "trajectory", ndim=2)
        _require(positions.shape[1] == 3, f"trajectory: shape {positions.shape}, expected (T, 3)")
        np.save(self._sequence_file(sequence, "trajectory.npy"), positions)
        self._has_trajectory = True

    # -- finishing ----------------------------------------------------------------------------
    def close(self) -> str:
        """Writes manifest.json, validates like ``paw4d-eval check`` (with gt= also against the
        dataset) and moves the directory into place. Returns the path. Raises paw4d.FormatError
        listing every problem (the partial directory is then kept for inspection)."""
        if self.closed:
            return self.path
        self._write_manifest()
        problems = _paw4d._check_prediction(self._tmp, self._gt)
        if problems:
            raise _paw4d.FormatError(f"{self._tmp}: {len(problems)} problem(s): " + "; ".join(problems) +
                                     " (fix them and write again)")
        if os.path.exists(self.path):
            shutil.rmtree(self.path)
        os.replace(self._tmp, self.path)
        self.closed = True
        return self.path

    def discard(self) -> None:
        """Removes what was written; nothing appears at `path`."""
        shutil.rmtree(self._tmp, ignore_errors=True)
        self.closed = True

    def __enter__(self) -> "PredictionWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.discard()

    # -- helpers ------------------------------------------------------------------------------
    def _write_manifest(self) -> None:
        # The C++ tools' one prediction manifest writer (formats::PredictionManifestJson).
        fields = self._fields
        dataset = fields.get("dataset", {})
        text = _paw4d._prediction_manifest(
            "paw4d-python", self._options, method=fields["method"], method_version=fields["method_version"],
            mesh_frame=fields["mesh_frame"], uses_gt_cameras=fields["uses_gt_cameras"],
            uses_gt_masks=fields["uses_gt_masks"], uses_gt_depth=fields["uses_gt_depth"],
            places_in_world=fields.get("places_in_world"), dataset_path=dataset.get("path", ""),
            dataset_sha256=dataset.get("manifest_sha256", ""), appearance=fields["appearance"],
            scale_free=fields.get("scale_free"), vertex_correspondence=fields["vertex_correspondence"],
            joint_layout=fields.get("joint_layout") or "", joint_map=fields.get("joint_map", []),
            trajectory_point=self._trajectory_point if self._has_trajectory else "",
            sequences=sorted(self._sequences))
        tmp = os.path.join(self._tmp, "manifest.json.tmp")
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(json.loads(text), f, indent=2)
            f.write("\n")
        os.replace(tmp, os.path.join(self._tmp, "manifest.json"))

    def _sequence_dir(self, sequence: str) -> str:
        self._require_open()
        _require(bool(sequence) and "/" not in sequence and "\\" not in sequence and sequence not in (".", ".."),
                 f"sequence {sequence!r}: must be a dataset sequence name (a folder name)")
        directory = os.path.join(self._tmp, sequence)
        if sequence not in self._sequences:
            os.makedirs(directory, exist_ok=True)
            self._sequences.append(sequence)
        return directory

    def _sequence_file(self, sequence: str, name: str) -> str:
        return os.path.join(self._sequence_dir(sequence), name)

    def _file(self, sequence: str, folder: str, frame: int, ext: str) -> str:
        frame = int(frame)
        _require(frame >= 0, f"frame {frame}: frames are 0-based")
        directory = os.path.join(self._sequence_dir(sequence), folder)
        os.makedirs(directory, exist_ok=True)
        return os.path.join(directory, f"{frame:06d}{ext}")

    def _require_open(self) -> None:
        if self.closed:
            raise _paw4d.UsageError(f"{self.path}: the writer is closed")


def _optional_bool(value: Optional[bool]) -> Optional[bool]:
    return None if value is None else bool(value)


def _dataset_record(dataset: str) -> Dict[str, str]:
    """The manifest's "dataset" entry: absolute path and SHA-256 of DATASET/manifest.json (what
    paw4d-eval checks when it scores without --gt)."""
    manifest = os.path.join(dataset, "manifest.json")
    try:
        with open(manifest, "rb") as f:
            digest = hashlib.sha256(f.read()).hexdigest()
    except OSError as e:
        raise _paw4d.IoError(f"{manifest}: cannot be read ({e.strerror}; gt= must be a PAW4D dataset directory)")
    return {"path": os.path.normpath(os.path.abspath(dataset)), "manifest_sha256": digest}


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise _paw4d.InvalidValueError(message)


def _finite_array(values: Any, name: str, ndim: int) -> np.ndarray:
    array = np.asarray(values)
    _require(array.dtype.kind in "fiu", f"{name}: dtype {array.dtype} is not real")
    array = array.astype(np.float64 if array.dtype == np.float64 else np.float32)
    _require(array.ndim == ndim, f"{name}: shape {array.shape}, expected {ndim} dimensions")
    _require(bool(np.isfinite(array).all()), f"{name}: contains NaN or infinity")
    return array
