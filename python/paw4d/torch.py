"""PyTorch datasets over a paw4d.Dataset (needs torch; Debian python3-torch).

FrameDataset: one item per frame of every selected sequence; ClipDataset: one item per window
of `length` consecutive frames (stride `stride`) inside a sequence. Items are dicts of tensors
that torch.utils.data.DataLoader's default collate batches:

  rgb                (3, H, W) float32 in [0, 1]          (clips: (L, 3, H, W))
  mask               (H, W) bool, True = animal           (clips: (L, H, W))
  depth              (H, W) float32 planar z in metres, 0 = nothing hit
  K                  (3, 3) float32 pixels
  world_from_camera  (4, 4) float32 camera-to-world (OpenCV axes, metres)
  joints             (35, 3) float32 world metres (only with "joints" in fields)
  vertices           (V, 3) float32 world metres (only with "mesh"; batch within one sequence)
  sequence, frame    the sequence name and frame index (clips: first frame)
Files are read lazily in __getitem__, so DataLoader workers share the reading.
"""
import os
from typing import Any, Dict, List, Optional, Sequence as Seq, Tuple, Union

import numpy as np
import torch
from torch.utils.data import Dataset as _TorchDataset

from .dataset import Dataset, Sequence

_FIELDS = ("rgb", "mask", "depth", "joints", "mesh")


def _open(dataset: Union[Dataset, str, "os.PathLike[str]"], split: Optional[str]) -> Dataset:
    return dataset if isinstance(dataset, Dataset) else Dataset(dataset, split=split)


def _check_fields(fields: Seq[str]) -> Tuple[str, ...]:
    for field in fields:
        if field not in _FIELDS:
            raise ValueError(f"unknown field {field!r}: use {', '.join(_FIELDS)}")
    return tuple(fields)


def frame_tensors(seq: Sequence, t: int, fields: Tuple[str, ...]) -> Dict[str, Any]:
    """Frame t of `seq` as the tensors documented above."""
    raw = seq.frame(t, fields=tuple(f for f in fields))
    out: Dict[str, Any] = {"sequence": seq.name, "frame": int(t),
                           "K": torch.from_numpy(raw["K"].astype(np.float32)),
                           "world_from_camera": torch.from_numpy(raw["world_from_camera"].astype(np.float32))}
    if "rgb" in fields:
        out["rgb"] = torch.from_numpy(raw["rgb"]).permute(2, 0, 1).float().div_(255.0)
    if "mask" in fields:
        out["mask"] = torch.from_numpy(raw["mask"] > 0)
    if "depth" in fields:
        out["depth"] = torch.from_numpy(raw["depth"])
    if "joints" in fields:
        if raw["joints"] is None:
            raise ValueError(f"{seq.path}: no joints.npy (drop 'joints' from fields)")
        out["joints"] = torch.from_numpy(np.ascontiguousarray(raw["joints"], dtype=np.float32))
    if "mesh" in fields:
        out["vertices"] = torch.from_numpy(raw["vertices"].astype(np.float32))
    return out


class FrameDataset(_TorchDataset):
    """Every frame of the selected sequences as a dict of tensors (see the module docstring).

    Args:
      dataset: a paw4d.Dataset or a dataset directory.
      split: with a directory: only this split ("eval" | "ablation"); None = all.
      sequences: only these sequence names (default: all of the dataset / split).
      fields: which of rgb, mask, depth, joints, mesh to load (cameras always).
    """

    def __init__(self, dataset: Union[Dataset, str, "os.PathLike[str]"], split: Optional[str] = None,
                 sequences: Optional[Seq[str]] = None, fields: Seq[str] = ("rgb", "mask", "depth")):
        self.dataset = _open(dataset, split)
        self.fields = _check_fields(fields)
        self.sequences: List[Sequence] = [self.dataset[n] for n in sequences] if sequences else list(self.dataset)
        self.index: List[Tuple[int, int]] = [(i, t) for i, s in enumerate(self.sequences) for t in range(len(s))]

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, i: int) -> Dict[str, Any]:
        s, t = self.index[i]
        return frame_tensors(self.sequences[s], t, self.fields)


class ClipDataset(_TorchDataset):
    """Windows of `length` consecutive frames (every `stride` frames) inside each sequence; the
    per-frame tensors are stacked along a new first axis of size `length`."""

    def __init__(self, dataset: Union[Dataset, str, "os.PathLike[str]"], length: int, stride: int = 1,
                 split: Optional[str] = None, sequences: Optional[Seq[str]] = None,
                 fields: Seq[str] = ("rgb", "mask", "depth")):
        if length < 1 or stride < 1:
            raise ValueError(f"length {length} and stride {stride} must be >= 1")
        self.dataset = _open(dataset, split)
        self.fields = _check_fields(fields)
        self.length = int(length)
        self.sequences: List[Sequence] = [self.dataset[n] for n in sequences] if sequences else list(self.dataset)
        self.index: List[Tuple[int, int]] = [(i, t) for i, s in enumerate(self.sequences)
                                             for t in range(0, len(s) - self.length + 1, stride)]

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, i: int) -> Dict[str, Any]:
        s, start = self.index[i]
        seq = self.sequences[s]
        frames = [frame_tensors(seq, start + k, self.fields) for k in range(self.length)]
        out: Dict[str, Any] = {"sequence": seq.name, "frame": start}
        for key, value in frames[0].items():
            if isinstance(value, torch.Tensor):
                out[key] = torch.stack([f[key] for f in frames])
        return out
