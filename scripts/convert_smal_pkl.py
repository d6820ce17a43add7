#!/usr/bin/python3
"""Convert a SMAL-family model pickle (SMAL, 35-joint SMAL, SMAL+, hSMAL) into the PAW4D model
npz (docs/formats/model.md).

Needs only Debian's /usr/bin/python3 and numpy: no chumpy, no scipy. The pickle is read with a
restricted unpickler that resolves only a fixed list of classes: chumpy.ch.Ch (and the other
chumpy classes) become a stub whose state dict holds the array under 'x'; scipy.sparse
csc/csr/coo matrices become a stub holding their index arrays; numpy arrays are rebuilt with
numpy's own reconstructors. Any other global in the file (os.system, builtins.eval, ...) stops
the conversion with an error, so nothing from the file is ever executed.

Usage:
  /usr/bin/python3 scripts/convert_smal_pkl.py --pkl smal_plus.pkl --out smal_plus.npz
      [--data-pkl smal_CVPR2017_data.pkl] [--joint-names names.json] [--shape-prefix beta]

The licences of SMAL, SMAL+ and hSMAL forbid redistribution: convert your own copy and keep the
npz to yourself.
"""
import argparse
import hashlib
import io
import json
import os
import pickle
import sys
import tempfile
import zipfile

import numpy as np

FORMAT_VERSION = "1.0.0"

SMAL35_JOINT_NAMES = [
    "root", "pelvis0", "spine", "spine0", "spine1", "spine2", "spine3",
    "left_front_leg1", "left_front_leg2", "left_front_leg3", "left_front_foot",
    "right_front_leg1", "right_front_leg2", "right_front_leg3", "right_front_foot",
    "neck", "head",
    "left_hind_leg1", "left_hind_leg2", "left_hind_leg3", "left_hind_foot",
    "right_hind_leg1", "right_hind_leg2", "right_hind_leg3", "right_hind_foot",
    "tail1", "tail2", "tail3", "tail4", "tail5", "tail6", "tail7",
    "mouth", "left_ear", "right_ear",
]

# Families of the SMAL v1 data file's cluster_means, in order.
SMAL_FAMILIES = ["cat", "dog", "horse", "cow", "hippo"]


class ConversionError(Exception):
    pass


class ChStub(object):
    """Stands in for chumpy objects: keeps the pickled state; the value is state['x']."""

    def __setstate__(self, state):
        self.__dict__["_state"] = state

    def value(self):
        state = self.__dict__.get("_state")
        if isinstance(state, dict) and "x" in state:
            return np.asarray(state["x"])
        raise ConversionError("a chumpy object without an 'x' array (a derived chumpy expression); "
                              "re-save the model with plain arrays")


class SparseStub(object):
    """Stands in for scipy.sparse matrices (csc, csr, coo)."""
    kind = None

    def __setstate__(self, state):
        self.__dict__["_state"] = state

    def dense(self):
        s = self.__dict__.get("_state") or {}
        shape = s.get("_shape", s.get("shape"))
        if shape is None:
            raise ConversionError("sparse matrix without a shape")
        shape = tuple(int(x) for x in shape)
        out = np.zeros(shape, dtype=np.float64)
        data = np.asarray(s["data"], dtype=np.float64)
        if self.kind == "coo":
            np.add.at(out, (np.asarray(s["row"]), np.asarray(s["col"])), data)
            return out
        indices, indptr = np.asarray(s["indices"]), np.asarray(s["indptr"])
        for outer in range(len(indptr) - 1):
            lo, hi = int(indptr[outer]), int(indptr[outer + 1])
            if self.kind == "csc":
                out[indices[lo:hi], outer] += data[lo:hi]
            else:
                out[outer, indices[lo:hi]] += data[lo:hi]
        return out


def _sparse_class(kind):
    return type("Sparse_" + kind, (SparseStub,), {"kind": kind})


_SPARSE = {k: _sparse_class(k) for k in ("csc", "csr", "coo")}


def _safe_reconstructor(cls, base, state):
    """copy_reg._reconstructor for protocol-0/1 pickles, limited to the stub classes."""
    if not (isinstance(cls, type) and issubclass(cls, (ChStub, SparseStub))):
        raise ConversionError("refusing to reconstruct %r" % (cls,))
    return cls.__new__(cls)


def _safe_encode(text, encoding="utf-8"):
    """_codecs.encode as Python 3 uses it to pickle bytes at protocol < 3 (latin-1 only)."""
    if not isinstance(text, str) or encoding.lower().replace("_", "-") not in ("latin1", "latin-1", "iso-8859-1"):
        raise ConversionError("refusing _codecs.encode(%r, %r)" % (type(text).__name__, encoding))
    return text.encode("latin1")


class RestrictedUnpickler(pickle.Unpickler):
    def find_class(self, module, name):
        if module.startswith("chumpy"):
            return ChStub
        if module.startswith("scipy.sparse"):
            for kind in ("csc", "csr", "coo"):
                if name == kind + "_matrix" or name == kind + "_array":
                    return _SPARSE[kind]
        if module in ("numpy.core.multiarray", "numpy._core.multiarray") and name in ("_reconstruct", "scalar"):
            return getattr(np.core.multiarray, name)
        if module == "numpy" and name in ("ndarray", "dtype"):
            return getattr(np, name)
        if module in ("copy_reg", "copyreg") and name == "_reconstructor":
            return _safe_reconstructor
        if module in ("__builtin__", "builtins") and name == "object":
            return object
        if module == "_codecs" and name == "encode":
            return _safe_encode
        raise ConversionError("refusing to load '%s.%s' from the pickle (only numpy arrays, chumpy "
                              "and scipy.sparse objects are allowed)" % (module, name))


def load_pickle(path):
    with open(path, "rb") as f:
        data = f.read()
    try:
        return RestrictedUnpickler(io.BytesIO(data), encoding="latin1").load()
    except ConversionError:
        raise
    except Exception as e:  # malformed pickle
        raise ConversionError("cannot read the pickle: %s" % e)


def as_array(obj, key):
    if isinstance(obj, ChStub):
        return obj.value()
    if isinstance(obj, SparseStub):
        return obj.dense()
    if isinstance(obj, np.ndarray):
        return obj
    if isinstance(obj, (list, tuple)):
        return np.asarray(obj)
    raise ConversionError("'%s' has unexpected type %s" % (key, type(obj).__name__))


def json_bytes(value):
    return np.frombuffer(json.dumps(value).encode("utf-8"), dtype=np.uint8)


def convert(args):
    src = load_pickle(args.pkl)
    if not isinstance(src, dict):
        raise ConversionError("the pickle holds a %s, expected a dict of model arrays" % type(src).__name__)
    src = {(k.decode("latin1") if isinstance(k, bytes) else k): v for k, v in src.items()}
    for key in ("v_template", "f", "shapedirs", "J_regressor", "weights", "kintree_table"):
        if key not in src:
            raise ConversionError("missing key '%s' (keys: %s)" % (key, ", ".join(sorted(src))))
    v = as_array(src["v_template"], "v_template").astype(np.float64)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ConversionError("v_template has shape %s, expected (V, 3)" % (v.shape,))
    nv = v.shape[0]
    f = as_array(src["f"], "f").astype(np.int64)
    shapedirs = as_array(src["shapedirs"], "shapedirs").astype(np.float64)
    if shapedirs.ndim == 2 and shapedirs.shape[0] == 3 * nv:
        shapedirs = shapedirs.reshape(nv, 3, -1)
    kintree = as_array(src["kintree_table"], "kintree_table").astype(np.int64)
    if kintree.ndim != 2 or kintree.shape[0] != 2:
        raise ConversionError("kintree_table has shape %s, expected (2, J)" % (kintree.shape,))
    nj = kintree.shape[1]
    kintree[0, kintree[0] >= 2**31] = -1  # SMPL pickles store the root's parent as 2^32 - 1
    # Joints must be listed parents first; SMPL-family files are, check anyway.
    order = list(kintree[1])
    if order != list(range(nj)):
        raise ConversionError("kintree_table row 1 is not 0..J-1; reordering joints is not supported")
    regressor = as_array(src["J_regressor"], "J_regressor").astype(np.float64)
    weights = as_array(src["weights"], "weights").astype(np.float64)
    out = {
        "v_template": v,
        "f": f.astype(np.int32),
        "shapedirs": shapedirs,
        "J_regressor": regressor,
        "weights": weights,
        "kintree_table": kintree,
    }
    if "posedirs" in src and src["posedirs"] is not None:
        posedirs = as_array(src["posedirs"], "posedirs").astype(np.float64)
        if posedirs.ndim == 2 and posedirs.shape[0] == 3 * nv:
            posedirs = posedirs.reshape(nv, 3, -1)
        out["posedirs"] = posedirs
    if args.joint_names:
        with open(args.joint_names, encoding="utf-8") as jf:
            names = json.load(jf)
        if len(names) != nj:
            raise ConversionError("%s lists %d names for %d joints" % (args.joint_names, len(names), nj))
    elif 33 <= nj <= 35:
        names = SMAL35_JOINT_NAMES[:nj]
    else:
        names = ["joint_%d" % k for k in range(nj)]
    nb = shapedirs.shape[2] if shapedirs.ndim == 3 else 0
    out["joint_names"] = json_bytes(names)
    out["shape_names"] = json_bytes(["%s_%d" % (args.shape_prefix, b) for b in range(nb)])
    if args.data_pkl:
        data = load_pickle(args.data_pkl)
        if not isinstance(data, dict):
            raise ConversionError("%s does not hold a dict" % args.data_pkl)
        data = {(k.decode("latin1") if isinstance(k, bytes) else k): val for k, val in data.items()}
        if "cluster_means" not in data:
            raise ConversionError("%s has no 'cluster_means'" % args.data_pkl)
        means = np.atleast_2d(as_array(data["cluster_means"], "cluster_means").astype(np.float64))
        if means.shape[1] > nb:
            raise ConversionError("cluster_means have %d coefficients, the model %d" % (means.shape[1], nb))
        presets = np.zeros((means.shape[0], nb))
        presets[:, :means.shape[1]] = means
        names_p = SMAL_FAMILIES[:len(means)] + ["family_%d" % i for i in range(len(SMAL_FAMILIES), len(means))]
        out["presets"] = presets
        out["preset_names"] = json_bytes(names_p)
    with open(args.pkl, "rb") as pf:
        digest = hashlib.sha256(pf.read()).hexdigest()
    info = {"format": "paw4d.model", "format_version": FORMAT_VERSION, "units": "source units",
            "source": "%s (sha256 %s) via convert_smal_pkl.py" % (os.path.basename(args.pkl), digest),
            "frame": "x forward, y left, z up"}
    out["info"] = json_bytes(info)
    for key, arr in out.items():
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            raise ConversionError("'%s' contains NaN or infinity" % key)
    # Atomic write: temporary file in the target folder, then rename.
    target = os.path.abspath(args.out)
    os.makedirs(os.path.dirname(target), exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".convert_", suffix=".npz", dir=os.path.dirname(target))
    os.close(fd)
    try:
        np.savez_compressed(tmp, **out)
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    print("wrote %s: %d vertices, %d faces, %d joints, %d shape coefficients%s" % (
        args.out, nv, f.shape[0], nj, nb, ", pose blendshapes" if "posedirs" in out else ""))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--pkl", required=True, help="input SMAL-family model pickle (.pkl)")
    p.add_argument("--out", required=True, help="output model file (.npz, docs/formats/model.md)")
    p.add_argument("--data-pkl", default=None,
                   help="optional SMAL data pickle whose 'cluster_means' become presets cat, dog, horse, cow, hippo")
    p.add_argument("--joint-names", default=None,
                   help="optional JSON list of joint names (default: SMAL names for 33-35 joints, else joint_k)")
    p.add_argument("--shape-prefix", default="beta", help="shape coefficient names are PREFIX_b (default: beta)")
    args = p.parse_args(argv)
    try:
        convert(args)
    except (ConversionError, OSError) as e:
        sys.stderr.write("convert_smal_pkl.py: %s: %s\n" % (args.pkl, e))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
