#!/usr/bin/python3
"""Convert a SMAL-family model pickle (SMAL, 35-joint SMAL, SMAL+, hSMAL) into the PAW4D model
npz (docs/formats/model.md), or a SMAL fit pickle into a PAW4D pose-parameter npz.

Needs only Debian's /usr/bin/python3 and numpy: no chumpy, no scipy. The real files are Python 2
pickles (protocol 0 or 2) holding chumpy objects rebuilt through
copy_reg._reconstructor(chumpy.ch.Ch, __builtin__.object, None), sets (chumpy's _dirty_vars),
numpy arrays (numpy.core.multiarray._reconstruct, numpy.ndarray, numpy.dtype) and a
scipy.sparse csc J_regressor. They are read with a restricted unpickler that resolves only a fixed
list of globals:
  chumpy classes            -> a stub keeping the pickled state (value: state['x'];
                               chumpy.reordering.Select: a[idxs] reshaped)
  scipy.sparse csc/csr/coo  -> a stub holding the index arrays, expanded to a dense array
  numpy _reconstruct/scalar, ndarray, dtype -> numpy's own reconstructors
  __builtin__/builtins object, set, frozenset (sets of plain values only),
  copy_reg/copyreg _reconstructor (stub classes only), _codecs.encode (latin-1 only)
Any other global in the file (os.system, builtins.eval, ...) stops the conversion with an error,
so nothing from the file is ever executed. Pickle protocols 0 to 5 are read; Python 2 byte
strings are decoded as latin-1.

The file is recognised by its content, and the converter says what it found: SMAL CVPR 2017
(33 joints, 41 betas), the 35-joint SMAL of SMALR / SMALST / AniMer (my_smpl_00781_4_all),
SMAL+ (35 joints, 145 betas), hSMAL (36 joints). A pickle that is not a model (a fit, a shape
data file, a pose prior, a UV layout) is refused with a message naming it and saying what to do.

Usage:
  /usr/bin/python3 scripts/convert_smal_pkl.py --pkl smal_CVPR2017.pkl --out smal.npz
      [--data-pkl smal_CVPR2017_data.pkl] [--pose-prior-pkl walking_toy_symmetric_pose_prior.pkl]
      [--joint-names names.json] [--shape-prefix beta]
  /usr/bin/python3 scripts/convert_smal_pkl.py --fit fit.pkl --out fit.npz
      (a SMAL fit {beta, pose, trans}; pose it with `paw4d-gen model pose`)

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

# Families of the SMAL CVPR 2017 data file's cluster_means, in order (the SMAL paper's five
# clusters of toy scans: felidae, canidae, equidae, bovidae, hippopotamidae).
SMAL_FAMILIES = ["cat", "dog", "horse", "cow", "hippo"]


class ConversionError(Exception):
    pass


# ---------------------------------------------------------------------------------------------
# Restricted unpickling
# ---------------------------------------------------------------------------------------------

class ChStub(object):
    """Stands in for chumpy objects: keeps the pickled state (Ch.__getstate__: the instance
    dict without _parents/_cache, e.g. {'x': array, '_dirty_vars': set(['x']), ...})."""
    chumpy_class = "Ch"

    def __setstate__(self, state):
        self.__dict__["_state"] = state

    def state(self):
        return self.__dict__.get("_state")

    def value(self):
        state = self.state()
        if isinstance(state, dict) and "x" in state:
            return as_plain_array(state["x"], "chumpy %s 'x'" % self.chumpy_class)
        raise ConversionError("a chumpy %s without an 'x' array (a derived chumpy expression); "
                              "re-save the model with plain arrays" % self.chumpy_class)


class ChSelectStub(ChStub):
    """chumpy.reordering.Select: value = a.r.ravel()[idxs], reshaped to preferred_shape."""
    chumpy_class = "Select"

    def value(self):
        state = self.state()
        if not (isinstance(state, dict) and "a" in state and "idxs" in state):
            raise ConversionError("a chumpy Select without 'a' and 'idxs'")
        base = as_plain_array(state["a"], "chumpy Select 'a'").ravel()
        idxs = np.asarray(state["idxs"]).astype(np.int64).ravel()
        if idxs.size and (idxs.min() < 0 or idxs.max() >= base.size):
            raise ConversionError("a chumpy Select indexes outside its array")
        out = base[idxs]
        shape = state.get("preferred_shape")
        return out.reshape(tuple(int(s) for s in shape)) if shape is not None else out


def _chumpy_class(name):
    if name == "Select":
        return ChSelectStub
    return type("Chumpy_" + name, (ChStub,), {"chumpy_class": name})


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
    if base is not object or state is not None:
        raise ConversionError("refusing copy_reg._reconstructor with base %r" % (base,))
    return cls.__new__(cls)


def _is_plain(value):
    """Values that run no code when hashed or compared: what chumpy's bookkeeping sets hold."""
    if value is None or isinstance(value, (bool, int, float, str, bytes)):
        return True
    return isinstance(value, tuple) and all(_is_plain(v) for v in value)


def _plain_items(kind, items):
    items = list(items)  # the pickle built this list itself: no code ran to make it
    for item in items:
        if not _is_plain(item):
            raise ConversionError("refusing a %s holding a %s (sets of plain values only)" %
                                  (kind, type(item).__name__))
    return items


def _safe_set(items=()):
    return set(_plain_items("set", items))


def _safe_frozenset(items=()):
    return frozenset(_plain_items("frozenset", items))


def _safe_encode(text, encoding="utf-8"):
    """_codecs.encode as Python 3 uses it to pickle bytes at protocol < 3 (latin-1 only)."""
    if not isinstance(text, str) or encoding.lower().replace("_", "-") not in ("latin1", "latin-1", "iso-8859-1"):
        raise ConversionError("refusing _codecs.encode(%r, %r)" % (type(text).__name__, encoding))
    return text.encode("latin1")


_BUILTINS = {"object": object, "set": _safe_set, "frozenset": _safe_frozenset}


class RestrictedUnpickler(pickle.Unpickler):
    def find_class(self, module, name):
        if module == "chumpy" or module.startswith("chumpy."):
            return _chumpy_class(name)
        if module == "scipy.sparse" or module.startswith("scipy.sparse."):
            for kind in ("csc", "csr", "coo"):
                if name == kind + "_matrix" or name == kind + "_array":
                    return _SPARSE[kind]
        if module in ("numpy.core.multiarray", "numpy._core.multiarray") and name in ("_reconstruct", "scalar"):
            return getattr(np.core.multiarray, name)
        if module == "numpy" and name in ("ndarray", "dtype"):
            return getattr(np, name)
        if module in ("copy_reg", "copyreg") and name == "_reconstructor":
            return _safe_reconstructor
        if module in ("__builtin__", "builtins") and name in _BUILTINS:
            return _BUILTINS[name]
        if module == "_codecs" and name == "encode":
            return _safe_encode
        raise ConversionError("refusing to load '%s.%s' from the pickle (only numpy arrays, chumpy "
                              "and scipy.sparse objects are allowed)" % (module, name))


def load_pickle(path):
    with open(path, "rb") as f:
        data = f.read()
    if data[:1] == b"\x80" and len(data) > 1 and data[1] > pickle.HIGHEST_PROTOCOL:
        raise ConversionError("pickle protocol %d is newer than this Python reads" % data[1])
    try:
        obj = RestrictedUnpickler(io.BytesIO(data), encoding="latin1").load()
    except ConversionError:
        raise
    except Exception as e:  # malformed pickle
        raise ConversionError("cannot read the pickle: %s" % e)
    if isinstance(obj, dict):
        obj = {(k.decode("latin1") if isinstance(k, bytes) else k): v for k, v in obj.items()}
    return obj


def as_plain_array(obj, key):
    if isinstance(obj, ChStub):
        return obj.value()
    if isinstance(obj, SparseStub):
        return obj.dense()
    if isinstance(obj, np.ndarray):
        return obj
    if isinstance(obj, (list, tuple, int, float)):
        return np.asarray(obj)
    raise ConversionError("'%s' has unexpected type %s" % (key, type(obj).__name__))


# ---------------------------------------------------------------------------------------------
# What the pickle is
# ---------------------------------------------------------------------------------------------

MODEL_KEYS = ("v_template", "f", "shapedirs", "J_regressor", "weights", "kintree_table")


def model_family(num_joints, num_betas):
    """Names the SMAL-family model from its joint and shape-coefficient counts."""
    if num_joints == 33:
        return "SMAL CVPR 2017 (smal_CVPR2017.pkl: 33 joints)"
    if num_joints == 35 and num_betas == 145:
        return "SMAL+ (35 joints, 145 shape coefficients)"
    if num_joints == 35:
        return ("35-joint SMAL (my_smpl_00781_4_all, as SMALR / SMALST / AniMer use it)")
    if num_joints == 36:
        return "hSMAL (36-joint horse model)"
    return "SMPL-style model with %d joints" % num_joints


def _shape_of(d, key):
    try:
        return tuple(as_plain_array(d[key], key).shape)
    except ConversionError:
        return "?"


def describe_non_model(d):
    """For a dict that is not a model: (what it is, what to do with it), or None."""
    keys = set(d)
    if {"beta", "pose"} <= keys or {"betas", "pose"} <= keys:
        pose_shape = _shape_of(d, "pose")
        return ("a SMAL fit (beta %s, pose %s, trans %s), not a model" % (
            _shape_of(d, "beta" if "beta" in d else "betas"), pose_shape,
            _shape_of(d, "trans") if "trans" in d else "none"),
                "convert it with --fit FIT.pkl --out fit.npz and pose it with `paw4d-gen model pose "
                "--model MODEL.npz --params fit.npz`")
    if "cluster_means" in keys:
        kind = ("the 35-joint SMAL shape data file (my_smpl_data_00781_4_all: cluster_means, cluster_cov, "
                "eigenvalues, shape_space_std)" if "shape_space_std" in keys or "eigenvalues" in keys else
                "the SMAL CVPR 2017 shape data file (smal_CVPR2017_data.pkl: cluster_means, cluster_cov, "
                "toys_betas)")
        return (kind + ", not a model",
                "pass it as --data-pkl next to --pkl MODEL.pkl: its cluster means become shape presets")
    if "mean_pose" in keys and ("pic" in keys or "cov" in keys):
        return ("a SMAL pose prior (mean_pose %s), not a model" % (_shape_of(d, "mean_pose"),),
                "pass it as --pose-prior-pkl next to --pkl MODEL.pkl: it is stored as the model's pose prior")
    if "vt" in keys or "ft" in keys:
        return ("a UV layout of the SMAL template (vt %s), not a model" % (_shape_of(d, "vt") if "vt" in d else "?",),
                "PAW4D does not need it: convert the model pickle (my_smpl_00781_4_all.pkl) instead")
    return None


def refuse_non_model(obj, path):
    if not isinstance(obj, dict):
        raise ConversionError("the pickle holds a %s, not a SMAL-family model (a dict of arrays); a "
                              "symmetry index list (symIdx.pkl) or similar cannot be converted" % type(obj).__name__)
    found = describe_non_model(obj) if not all(k in obj for k in MODEL_KEYS) else None
    if found:
        what, todo = found
        raise ConversionError("this is %s: %s" % (what, todo))
    for key in MODEL_KEYS:
        if key not in obj:
            raise ConversionError("missing key '%s' (keys: %s): not a SMAL-family model" % (key, ", ".join(sorted(obj))))


# ---------------------------------------------------------------------------------------------
# Model conversion
# ---------------------------------------------------------------------------------------------

def json_bytes(value):
    return np.frombuffer(json.dumps(value).encode("utf-8"), dtype=np.uint8)


def read_model_arrays(src):
    v = as_plain_array(src["v_template"], "v_template").astype(np.float64)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ConversionError("v_template has shape %s, expected (V, 3)" % (v.shape,))
    nv = v.shape[0]
    f = as_plain_array(src["f"], "f").astype(np.int64)
    shapedirs = as_plain_array(src["shapedirs"], "shapedirs").astype(np.float64)
    if shapedirs.ndim == 2 and shapedirs.shape[0] == 3 * nv:
        shapedirs = shapedirs.reshape(nv, 3, -1)
    kintree = as_plain_array(src["kintree_table"], "kintree_table").astype(np.int64)
    if kintree.ndim != 2 or kintree.shape[0] != 2:
        raise ConversionError("kintree_table has shape %s, expected (2, J)" % (kintree.shape,))
    nj = kintree.shape[1]
    kintree[0, kintree[0] >= 2**31] = -1  # SMPL pickles store the root's parent as 2^32 - 1
    if list(kintree[1]) != list(range(nj)):
        raise ConversionError("kintree_table row 1 is not 0..J-1; reordering joints is not supported")
    out = {
        "v_template": v,
        "f": f.astype(np.int32),
        "shapedirs": shapedirs,
        "J_regressor": as_plain_array(src["J_regressor"], "J_regressor").astype(np.float64),
        "weights": as_plain_array(src["weights"], "weights").astype(np.float64),
        "kintree_table": kintree,
    }
    if "posedirs" in src and src["posedirs"] is not None:
        posedirs = as_plain_array(src["posedirs"], "posedirs").astype(np.float64)
        if posedirs.ndim == 2 and posedirs.shape[0] == 3 * nv:
            posedirs = posedirs.reshape(nv, 3, -1)
        out["posedirs"] = posedirs
    return out


def data_presets(path, num_betas):
    """Shape presets from a SMAL data pickle: (names, (P, B) array, description)."""
    data = load_pickle(path)
    if not isinstance(data, dict) or "cluster_means" not in data:
        found = describe_non_model(data) if isinstance(data, dict) else None
        what = found[0] if found else "a %s without 'cluster_means'" % type(data).__name__
        raise ConversionError("--data-pkl %s: this is %s; expected a SMAL shape data file "
                              "(smal_CVPR2017_data.pkl or my_smpl_data_00781_4_all.pkl)" % (path, what))
    means = np.atleast_2d(as_plain_array(data["cluster_means"], "cluster_means").astype(np.float64))
    if means.shape[1] > num_betas:
        raise ConversionError("--data-pkl %s: cluster_means have %d coefficients, the model %d: a data file of "
                              "another model?" % (path, means.shape[1], num_betas))
    presets = np.zeros((means.shape[0], num_betas))
    presets[:, :means.shape[1]] = means
    if len(means) == len(SMAL_FAMILIES):
        names = list(SMAL_FAMILIES)
    else:
        names = ["family_%d" % i for i in range(len(means))]
    extras = [k for k in ("cluster_cov", "toys_betas", "eigenvalues", "shape_space_std") if k in data]
    kind = "00781 data" if ("eigenvalues" in data or "shape_space_std" in data) else "CVPR 2017 data"
    return names, presets, "%s (%s)" % (kind, ", ".join(["cluster_means"] + extras))


def pose_prior(path, num_joints):
    """A SMALR / SMALify pose prior {'mean_pose', 'pic' (Cholesky factor of the precision),
    optionally 'cov'} as (dims, mean, covariance): dims are the entries of the 3J axis-angle pose
    vector the prior covers (102 dims = joints 1..34 of a 35-joint model, global rotation
    excluded; 105 dims = all of them)."""
    prior = load_pickle(path)
    if not isinstance(prior, dict) or "mean_pose" not in prior or not ("pic" in prior or "cov" in prior):
        found = describe_non_model(prior) if isinstance(prior, dict) else None
        what = found[0] if found else "a %s without 'mean_pose' and 'pic'" % type(prior).__name__
        raise ConversionError("--pose-prior-pkl %s: this is %s; expected a SMAL pose prior "
                              "(mean_pose, pic)" % (path, what))
    mean = as_plain_array(prior["mean_pose"], "mean_pose").astype(np.float64).ravel()
    d = mean.size
    full = 3 * num_joints
    if d == full:
        dims = np.arange(full)
    elif d == full - 3:
        dims = np.arange(3, full)
    else:
        raise ConversionError("--pose-prior-pkl %s: mean_pose has %d dims, the model's pose %d (or %d without "
                              "the global rotation): a prior of another model?" % (path, d, full, full - 3))
    if "cov" in prior:
        cov = as_plain_array(prior["cov"], "cov").astype(np.float64)
    else:
        pic = as_plain_array(prior["pic"], "pic").astype(np.float64)
        if pic.shape != (d, d):
            raise ConversionError("--pose-prior-pkl %s: pic has shape %s, expected (%d, %d)" % (path, pic.shape, d, d))
        precision = pic.dot(pic.T)  # SMALR: pic = cholesky(inverse covariance)
        try:
            cov = np.linalg.inv(precision)
        except np.linalg.LinAlgError:
            raise ConversionError("--pose-prior-pkl %s: the precision pic·picᵀ is singular" % path)
    if cov.shape != (d, d):
        raise ConversionError("--pose-prior-pkl %s: covariance has shape %s, expected (%d, %d)" % (path, cov.shape, d, d))
    return dims, mean, 0.5 * (cov + cov.T)


def joint_names_for(args, num_joints):
    if args.joint_names:
        with open(args.joint_names, encoding="utf-8") as jf:
            names = json.load(jf)
        if len(names) != num_joints:
            raise ConversionError("%s lists %d names for %d joints" % (args.joint_names, len(names), num_joints))
        return names
    if 33 <= num_joints <= 35:
        return SMAL35_JOINT_NAMES[:num_joints]
    return ["joint_%d" % k for k in range(num_joints)]


def check_finite(out):
    for key, arr in out.items():
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            raise ConversionError("'%s' contains NaN or infinity" % key)


def write_npz_atomically(path, arrays):
    """Temporary file in the target folder, then rename: no half-written output."""
    target = os.path.abspath(path)
    os.makedirs(os.path.dirname(target), exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".convert_", suffix=".npz", dir=os.path.dirname(target))
    os.close(fd)
    try:
        # C order: Python 2 pickles may hold Fortran-ordered arrays (numpy keeps the order through
        # savez), and the C++ npy reader reads C order only.
        np.savez_compressed(tmp, **{k: np.ascontiguousarray(v) for k, v in arrays.items()})
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def sha256_of(path):
    with open(path, "rb") as pf:
        return hashlib.sha256(pf.read()).hexdigest()


def convert_model(args):
    src = load_pickle(args.pkl)
    refuse_non_model(src, args.pkl)
    out = read_model_arrays(src)
    nv = out["v_template"].shape[0]
    nj = out["kintree_table"].shape[1]
    nb = out["shapedirs"].shape[2] if out["shapedirs"].ndim == 3 else 0
    family = model_family(nj, nb)
    out["joint_names"] = json_bytes(joint_names_for(args, nj))
    out["shape_names"] = json_bytes(["%s_%d" % (args.shape_prefix, b) for b in range(nb)])
    notes = []
    if args.data_pkl:
        names, presets, what = data_presets(args.data_pkl, nb)
        out["presets"] = presets
        out["preset_names"] = json_bytes(names)
        notes.append("presets %s from the %s" % (", ".join(names), what))
    if args.pose_prior_pkl:
        dims, mean, cov = pose_prior(args.pose_prior_pkl, nj)
        out["pose_prior_dims"] = dims.astype(np.int64)
        out["pose_prior_mean"] = mean
        out["pose_prior_cov"] = cov
        notes.append("pose prior over %d pose dims" % dims.size)
    info = {"format": "paw4d.model", "format_version": FORMAT_VERSION, "units": "source units",
            "source": "%s (sha256 %s) via convert_smal_pkl.py" % (os.path.basename(args.pkl), sha256_of(args.pkl)),
            "family": family, "frame": "x forward, y left, z up"}
    out["info"] = json_bytes(info)
    check_finite(out)
    write_npz_atomically(args.out, out)
    print("found %s; wrote %s: %d vertices, %d faces, %d joints, %d shape coefficients%s%s" % (
        family, args.out, nv, out["f"].shape[0], nj, nb, ", pose blendshapes" if "posedirs" in out else "",
        "".join("; " + n for n in notes)))


# ---------------------------------------------------------------------------------------------
# Fit conversion
# ---------------------------------------------------------------------------------------------

def convert_fit(args):
    """A SMAL fit {beta (B,), pose (3J,), trans (3,)} (SMALR / SMALify / the SMAL demo fits) into
    the pose-parameter npz that `paw4d-gen model pose --params` reads (docs/formats/model.md)."""
    fit = load_pickle(args.fit)
    if not isinstance(fit, dict):
        raise ConversionError("the pickle holds a %s, expected a SMAL fit dict {beta, pose, trans}" % type(fit).__name__)
    beta_key = "beta" if "beta" in fit else ("betas" if "betas" in fit else None)
    if beta_key is None or "pose" not in fit:
        if all(k in fit for k in MODEL_KEYS):
            raise ConversionError("this is a SMAL-family model, not a fit: convert it with --pkl")
        found = describe_non_model(fit)
        what = found[0] if found else "a dict with keys %s" % ", ".join(sorted(fit))
        raise ConversionError("this is %s; expected a SMAL fit with 'beta' and 'pose'" % what)
    betas = as_plain_array(fit[beta_key], beta_key).astype(np.float64).ravel()
    pose = as_plain_array(fit["pose"], "pose").astype(np.float64).ravel()
    if pose.size % 3:
        raise ConversionError("'pose' has %d values, expected 3 per joint" % pose.size)
    trans = (as_plain_array(fit["trans"], "trans").astype(np.float64).ravel() if "trans" in fit else np.zeros(3))
    if trans.size != 3:
        raise ConversionError("'trans' has %d values, expected 3" % trans.size)
    out = {"betas": betas, "pose": pose.reshape(-1, 3), "trans": trans,
           "info": json_bytes({"format": "paw4d.model_params", "format_version": FORMAT_VERSION,
                               "source": "%s (sha256 %s) via convert_smal_pkl.py --fit" % (
                                   os.path.basename(args.fit), sha256_of(args.fit)),
                               "pose": "axis-angle radians, row 0 = global orientation"})}
    check_finite(out)
    write_npz_atomically(args.out, out)
    print("found a SMAL fit: %d shape coefficients, %d joints (%s); wrote %s" % (
        betas.size, pose.size // 3, model_family(pose.size // 3, betas.size).split(" (")[0], args.out))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--pkl", help="input SMAL-family model pickle (.pkl)")
    source.add_argument("--fit", help="input SMAL fit pickle {beta, pose, trans} (.pkl) instead of a model")
    p.add_argument("--out", required=True, help="output file (.npz, docs/formats/model.md)")
    p.add_argument("--data-pkl", default=None,
                   help="optional SMAL shape data pickle (smal_CVPR2017_data.pkl, my_smpl_data_00781_4_all.pkl) "
                        "whose 'cluster_means' become presets cat, dog, horse, cow, hippo")
    p.add_argument("--pose-prior-pkl", default=None,
                   help="optional SMALR / SMALify pose prior pickle (mean_pose + pic, 102 or 105 dims for 35 "
                        "joints) stored as pose_prior_dims / pose_prior_mean / pose_prior_cov")
    p.add_argument("--joint-names", default=None,
                   help="optional JSON list of joint names (default: SMAL names for 33-35 joints, else joint_k)")
    p.add_argument("--shape-prefix", default="beta", help="shape coefficient names are PREFIX_b (default: beta)")
    args = p.parse_args(argv)
    if args.fit and (args.data_pkl or args.pose_prior_pkl or args.joint_names):
        p.error("--data-pkl, --pose-prior-pkl and --joint-names go with --pkl, not --fit")
    try:
        if args.fit:
            convert_fit(args)
        else:
            convert_model(args)
    except (ConversionError, OSError) as e:
        sys.stderr.write("convert_smal_pkl.py: %s: %s\n" % (args.fit or args.pkl, e))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
