"""paw4d.Dataset: a PAW4D dataset directory (docs/formats/dataset.md) read lazily.

Nothing but the dataset manifest is read when a Dataset is opened; each accessor reads its file
when called (cameras, joints and meta once per sequence, then cached). Every file goes through
the toolkit's own readers, so Python sees exactly what paw4d-eval sees.

Dtypes, shapes, units (T frames, H x W pixels, V vertices, F faces):
  Sequence.rgb(t)      (H, W, 3) uint8 RGB
  Sequence.mask(t)     (H, W) uint8, 0 = background, 255 = animal
  Sequence.depth(t)    (H, W) float32, planar camera z in metres, 0 = nothing hit
  Sequence.mesh(t)     (vertices (V, 3) float64 metres in WORLD coordinates, faces (F, 3) int32);
                       same V, F and vertex order in every frame of a sequence
  Sequence.cameras     Cameras: K (T, 3, 3) float64 pixels, world_from_camera (T, 4, 4) float64
                       (camera-to-world, OpenCV axes: x right, y down, z forward; metres)
  Sequence.joints      (T, 35, 3) float32 world joints in metres (SMAL 35-joint layout) or None
  Sequence.meta        dict: meta.json of the sequence
World: right-handed, Z up, ground z = 0. Frames are 0-based.
"""
import json
import os
from dataclasses import dataclass
from typing import Any, Dict, Iterator, List, Optional, Tuple, Union

import numpy as np

from . import _paw4d

PathLike = Union[str, "os.PathLike[str]"]


@dataclass(frozen=True)
class Cameras:
    """Per-frame pinhole cameras of one sequence (OpenCV convention, integer pixel centres)."""

    K: np.ndarray                  # (T, 3, 3) float64, pixels
    world_from_camera: np.ndarray  # (T, 4, 4) float64, camera-to-world, metres
    width: int                     # pixels
    height: int                    # pixels

    @property
    def camera_from_world(self) -> np.ndarray:
        """(T, 4, 4) float64 world-to-camera transforms (extrinsics)."""
        return np.linalg.inv(self.world_from_camera)

    def __len__(self) -> int:
        return int(self.K.shape[0])


def cameras_from_file(path: str) -> Cameras:
    raw = _paw4d.read_cameras(path)
    sizes = raw["image_size"]
    if len(sizes) and not (sizes == sizes[0]).all():
        raise _paw4d.FormatError(f"{path}: image size changes between frames (paw4d.Dataset needs one size)")
    width, height = (int(sizes[0][0]), int(sizes[0][1])) if len(sizes) else (0, 0)
    return Cameras(K=raw["K"], world_from_camera=raw["world_from_camera"], width=width, height=height)


class Sequence:
    """One sequence of a PAW4D dataset; files are read on access."""

    def __init__(self, root: str, entry: Dict[str, Any]):
        self.name: str = entry["name"]
        self.species: str = entry["species"]
        self.camera_mode: str = entry["camera_mode"]
        self.split: str = entry["split"]
        self.num_frames: int = int(entry["num_frames"])
        self.fps: float = float(entry["fps"])  # frames per second
        self.path: str = _inside(root, self.name)
        self._meta: Optional[Dict[str, Any]] = None
        self._cameras: Optional[Cameras] = None
        self._joints: Optional[np.ndarray] = None
        self._joints_read = False

    def __len__(self) -> int:
        return self.num_frames

    def __repr__(self) -> str:
        return f"paw4d.Sequence({self.name!r}, {self.num_frames} frames, split {self.split!r})"

    def __iter__(self) -> Iterator[Dict[str, Any]]:
        for t in range(self.num_frames):
            yield self.frame(t)

    def _frame_file(self, folder: str, t: int, ext: str) -> str:
        t = int(t)
        if not 0 <= t < self.num_frames:
            raise IndexError(f"{self.path}: frame {t} is outside [0, {self.num_frames})")
        return os.path.join(self.path, folder, f"{t:06d}{ext}")

    def rgb(self, t: int) -> np.ndarray:
        """Frame t's colour image: (H, W, 3) uint8 RGB."""
        return _paw4d.read_image(self._frame_file("rgb", t, ".png"))

    def mask(self, t: int) -> np.ndarray:
        """Frame t's animal mask: (H, W) uint8, 0 background, 255 animal."""
        return _paw4d.read_mask(self._frame_file("mask", t, ".png"))

    def depth(self, t: int) -> np.ndarray:
        """Frame t's planar depth: (H, W) float32 camera z in metres, 0 where nothing was hit."""
        return _paw4d.read_depth(self._frame_file("depth", t, ".exr"))

    def mesh(self, t: int) -> Tuple[np.ndarray, np.ndarray]:
        """Frame t's GT mesh in world coordinates: (vertices (V, 3) float64 m, faces (F, 3) int32)."""
        return _paw4d.read_mesh(self._frame_file("mesh", t, ".ply"))

    @property
    def cameras(self) -> Cameras:
        """All frames' cameras: K (T, 3, 3) px, world_from_camera (T, 4, 4), width, height (px)."""
        if self._cameras is None:
            self._cameras = cameras_from_file(os.path.join(self.path, "cameras.json"))
            if len(self._cameras) != self.num_frames:
                raise _paw4d.FormatError(f"{self.path}/cameras.json: {len(self._cameras)} cameras for "
                                         f"{self.num_frames} frames (re-render the sequence)")
        return self._cameras

    @property
    def joints(self) -> Optional[np.ndarray]:
        """(T, 35, 3) float32 world joints in metres (SMAL layout), or None when the source has none."""
        if not self._joints_read:
            path = os.path.join(self.path, "joints.npy")
            self._joints = np.load(path, allow_pickle=False) if os.path.exists(path) else None
            self._joints_read = True
        return self._joints

    @property
    def meta(self) -> Dict[str, Any]:
        """meta.json of the sequence (docs/formats/dataset.md): width, height, source, camera, render, ..."""
        if self._meta is None:  # read and checked by the toolkit's one meta.json reader
            self._meta = json.loads(_paw4d._read_sequence_meta(self.path))
        return self._meta

    def frame(self, t: int, fields: Tuple[str, ...] = ("rgb", "mask", "depth")) -> Dict[str, Any]:
        """Frame t as a dict: the requested image fields plus K (3, 3), world_from_camera (4, 4), frame, sequence."""
        out: Dict[str, Any] = {"sequence": self.name, "frame": int(t)}
        readers = {"rgb": self.rgb, "mask": self.mask, "depth": self.depth}
        for field in fields:
            if field == "mesh":
                out["vertices"], out["faces"] = self.mesh(t)
            elif field == "joints":
                joints = self.joints
                out["joints"] = None if joints is None else joints[t]
            elif field in readers:
                out[field] = readers[field](t)
            else:
                raise ValueError(f"unknown frame field {field!r}: use rgb, mask, depth, mesh, joints")
        cams = self.cameras
        out["K"] = cams.K[t]
        out["world_from_camera"] = cams.world_from_camera[t]
        return out


class Dataset:
    """A PAW4D dataset directory; ``len``, iteration, ``ds[i]`` or ``ds["name"]`` give Sequences.

    Args:
      path: the dataset directory (holds manifest.json; docs/formats/dataset.md).
      split: only the sequences of this split ("eval" | "ablation"); None (default) = all.
    Raises paw4d.IoError / paw4d.FormatError (one line: file, problem, what to do) when the
    directory or its manifest is missing, of another major version or malformed.
    """

    def __init__(self, path: PathLike, split: Optional[str] = None):
        self.path: str = os.fspath(path)
        manifest = _paw4d._read_dataset_manifest(self.path)
        self.format_version: str = manifest["format_version"]
        self.manifest_sha256: str = manifest["sha256"]
        entries = [e for e in manifest["sequences"] if split is None or e["split"] == split]
        self._sequences: List[Sequence] = [Sequence(self.path, e) for e in entries]
        self._by_name = {s.name: s for s in self._sequences}

    @property
    def sequence_names(self) -> List[str]:
        return [s.name for s in self._sequences]

    def __len__(self) -> int:
        return len(self._sequences)

    def __iter__(self) -> Iterator[Sequence]:
        return iter(self._sequences)

    def __getitem__(self, key: Union[int, str]) -> Sequence:
        if isinstance(key, str):
            if key not in self._by_name:
                raise KeyError(f"{self.path}: no sequence {key!r} (sequences: {', '.join(self._by_name)})")
            return self._by_name[key]
        return self._sequences[key]

    def __repr__(self) -> str:
        return f"paw4d.Dataset({self.path!r}, {len(self)} sequences)"


def _inside(root: str, name: str) -> str:
    # A sequence name from the manifest must name a folder inside the dataset (no "..", no "/").
    if not name or name in (".", "..") or "/" in name or "\\" in name:
        raise _paw4d.FormatError(f"{root}/manifest.json: sequence name {name!r} is not a folder name "
                                 "(fix the manifest)")
    return os.path.join(root, name)
