"""Writes pickles opcode for opcode as Python 2.7's pickle.Pickler writes them, for the types that
occur in SMAL-family files: the real smal_CVPR2017*.pkl, my_smpl_*_00781*.pkl, SMALR pose priors
and SMAL fits were written by Python 2 with chumpy, numpy and scipy objects inside.

Python 3 cannot produce these streams (it has no `__builtin__`/`copy_reg` modules, writes bytes
through `_codecs.encode` and sets through its own reduce), so the fixtures of the converter's
tests are built here by hand:

- protocol 0: `(dp0`, `S'...'` strings with Python 2's repr escapes, `I01`/`I00` booleans,
  `p<n>`/`g<n>` memo, `c<module>\\n<name>\\n` globals, `s` per dict item, `a` per list item;
- protocol 2: `\\x80\\x02`, `U`/`T` byte strings, `K`/`M`/`J` ints, `\\x88`/`\\x89` booleans,
  TUPLE1-3, `q`/`r` memo, `h`/`j` gets, MARK ... SETITEMS / APPENDS, NEWOBJ for objects;
- a new-style object (chumpy.ch.Ch, scipy.sparse.csc.csc_matrix) is rebuilt with
  `copy_reg._reconstructor(cls, __builtin__.object, None)` + BUILD(state) at protocol 0 and with
  `cls.__new__(cls)` (NEWOBJ) + BUILD(state) at protocol 2;
- a numpy array is `numpy.core.multiarray._reconstruct(numpy.ndarray, (0,), 'b')` + BUILD of
  `(1, shape, dtype, is_fortran, rawdata)`, its dtype `numpy.dtype('f8', 0, 1)` + BUILD of
  `(3, '<', None, None, None, -1, -1, 0)`;
- a set is `__builtin__.set([items])` (REDUCE, no BUILD).

Strings are memoised by value, which matches CPython 2's interning of the short identifier-like
strings these files hold (the real files re-use 'x' and 'b' through `g<n>`).
"""
import struct

import numpy as np


class Global(object):
    """A module-level name, written as GLOBAL."""

    def __init__(self, module, name):
        self.module, self.name = module, name


class Py2Object(object):
    """An instance of a new-style class `module.name` whose pickled state is `state` (a dict
    whose items are written in the given order)."""

    def __init__(self, module, name, state_items):
        self.cls = Global(module, name)
        self.state_items = list(state_items)


class Py2Set(object):
    def __init__(self, items):
        self.items = list(items)


class Py2Dict(object):
    """A dict whose items keep the given order (Python 2 wrote them in hash order)."""

    def __init__(self, items):
        self.items = list(items)


def chumpy_ch(array, dirty_vars=True):
    """chumpy.ch.Ch as Ch.__getstate__ leaves it: __dict__ minus _parents and _cache. Files
    written by older chumpy versions hold 'x' only (dirty_vars=False)."""
    if not dirty_vars:
        return Py2Object("chumpy.ch", "Ch", [("x", array)])
    return Py2Object("chumpy.ch", "Ch", [
        ("_make_sparse", False), ("_dirty_vars", Py2Set(["x"])), ("_itr", None),
        ("_depends_on_deps", Py2Dict([])), ("_make_dense", False), ("x", array)])


def scipy_csc(dense):
    """scipy.sparse.csc.csc_matrix as scipy 0.x pickled it (its __dict__)."""
    dense = np.asarray(dense, dtype=np.float64)
    data, indices, indptr = [], [], [0]
    for c in range(dense.shape[1]):
        rows = np.nonzero(dense[:, c])[0]
        indices.extend(rows.tolist())
        data.extend(dense[rows, c].tolist())
        indptr.append(len(indices))
    return Py2Object("scipy.sparse.csc", "csc_matrix", [
        ("_shape", tuple(int(s) for s in dense.shape)), ("maxprint", 50),
        ("indices", np.array(indices, dtype=np.int32)), ("indptr", np.array(indptr, dtype=np.int32)),
        ("data", np.array(data, dtype=np.float64)), ("format", "csc")])


def _py2_repr(data):
    """repr() of a Python 2 str (bytes), as protocol 0 writes it after 'S'."""
    quote = b'"' if (b"'" in data and b'"' not in data) else b"'"
    out = bytearray(quote)
    for byte in data:
        ch = bytes([byte])
        if ch == quote or ch == b"\\":
            out += b"\\" + ch
        elif ch == b"\t":
            out += b"\\t"
        elif ch == b"\n":
            out += b"\\n"
        elif ch == b"\r":
            out += b"\\r"
        elif byte < 0x20 or byte >= 0x7F:
            out += b"\\x%02x" % byte
        else:
            out += ch
    out += quote
    return bytes(out)


def _dtype_descr(dtype):
    dtype = np.dtype(dtype)
    order = "|" if dtype.itemsize == 1 else "<"
    return "%s%d" % (dtype.kind, dtype.itemsize), order


class Py2Pickler(object):
    def __init__(self, protocol):
        assert protocol in (0, 2)
        self.protocol = protocol
        self.out = bytearray()
        self.memo = {}

    # -- memo ----------------------------------------------------------------------------------
    def _put(self, key):
        index = len(self.memo)
        self.memo[key] = index
        if self.protocol == 0:
            self.out += b"p%d\n" % index
        elif index < 256:
            self.out += b"q" + bytes([index])
        else:
            self.out += b"r" + struct.pack("<I", index)

    def _get(self, key):
        index = self.memo[key]
        if self.protocol == 0:
            self.out += b"g%d\n" % index
        elif index < 256:
            self.out += b"h" + bytes([index])
        else:
            self.out += b"j" + struct.pack("<I", index)

    # -- scalars -------------------------------------------------------------------------------
    def _save_str(self, text):
        data = text.encode("latin1") if isinstance(text, str) else bytes(text)
        key = ("str", data)
        if key in self.memo:
            return self._get(key)
        if self.protocol == 0:
            self.out += b"S" + _py2_repr(data) + b"\n"
        elif len(data) < 256:
            self.out += b"U" + bytes([len(data)]) + data
        else:
            self.out += b"T" + struct.pack("<i", len(data)) + data
        self._put(key)

    def _save_int(self, value):
        if self.protocol == 0:
            self.out += b"I%d\n" % value
        elif 0 <= value < 256:
            self.out += b"K" + bytes([value])
        elif 0 <= value < 65536:
            self.out += b"M" + struct.pack("<H", value)
        else:
            self.out += b"J" + struct.pack("<i", value)

    def _save_bool(self, value):
        if self.protocol == 0:
            self.out += b"I01\n" if value else b"I00\n"
        else:
            self.out += b"\x88" if value else b"\x89"

    def _save_float(self, value):
        if self.protocol == 0:
            self.out += b"F" + repr(float(value)).encode("ascii") + b"\n"
        else:
            self.out += b"G" + struct.pack(">d", value)

    # -- containers ----------------------------------------------------------------------------
    def _save_tuple(self, items):
        if not items:
            self.out += b"(t" if self.protocol == 0 else b")"  # Python 2 memoises no empty tuple
            return
        if self.protocol == 2 and len(items) <= 3:
            for item in items:
                self.save(item)
            self.out += {1: b"\x85", 2: b"\x86", 3: b"\x87"}[len(items)]
        else:
            self.out += b"("
            for item in items:
                self.save(item)
            self.out += b"t"
        self._put(("tuple", id(items), len(self.memo)))

    def _save_list(self, items):
        if self.protocol == 0:
            self.out += b"(l"
        else:
            self.out += b"]"
        self._put(("list", id(items), len(self.memo)))
        if self.protocol == 0:
            for item in items:
                self.save(item)
                self.out += b"a"
        elif len(items) == 1:
            self.save(items[0])
            self.out += b"a"
        elif items:
            self.out += b"("
            for item in items:
                self.save(item)
            self.out += b"e"

    def _save_dict_items(self, items):
        if self.protocol == 0:
            self.out += b"(d"
        else:
            self.out += b"}"
        self._put(("dict", id(items), len(self.memo)))
        if self.protocol == 0:
            for key, value in items:
                self.save(key)
                self.save(value)
                self.out += b"s"
        elif len(items) == 1:
            self.save(items[0][0])
            self.save(items[0][1])
            self.out += b"s"
        elif items:
            self.out += b"("
            for key, value in items:
                self.save(key)
                self.save(value)
            self.out += b"u"

    def _save_global(self, glob):
        key = ("global", glob.module, glob.name)
        if key in self.memo:
            return self._get(key)
        self.out += b"c" + glob.module.encode("ascii") + b"\n" + glob.name.encode("ascii") + b"\n"
        self._put(key)

    # -- objects -------------------------------------------------------------------------------
    def _save_reduce(self, func, args, state=None, has_state=True):
        self._save_global(func)
        self._save_tuple(args)
        self.out += b"R"
        self._put(("obj", len(self.memo)))
        if has_state:
            self.save(state)
            self.out += b"b"

    def _save_object(self, obj):
        if self.protocol == 0:
            self._save_reduce(Global("copy_reg", "_reconstructor"),
                              (obj.cls, Global("__builtin__", "object"), None), has_state=False)
        else:
            self._save_global(obj.cls)
            self.out += b")\x81"
            self._put(("obj", len(self.memo)))
        self._save_dict_items(obj.state_items)
        self.out += b"b"

    def _save_dtype(self, dtype):
        descr, order = _dtype_descr(dtype)
        key = ("dtype", descr)
        if key in self.memo:
            return self._get(key)
        self._save_reduce(Global("numpy", "dtype"), (descr, 0, 1), has_state=False)
        self.memo[key] = self.memo.pop(("obj", len(self.memo) - 1))
        self._save_tuple((3, order, None, None, None, -1, -1, 0))
        self.out += b"b"

    def _save_ndarray(self, array):
        fortran = bool(array.flags.f_contiguous and not array.flags.c_contiguous)
        raw = array.tobytes(order="F" if fortran else "C")
        self._save_reduce(Global("numpy.core.multiarray", "_reconstruct"),
                          (Global("numpy", "ndarray"), (0,), "b"), has_state=False)
        self.out += b"("
        self._save_int(1)
        self._save_tuple(tuple(int(s) for s in array.shape))
        self._save_dtype(array.dtype)
        self._save_bool(fortran)
        self._save_str(raw)
        self.out += b"t"
        self._put(("tuple", len(self.memo)))
        self.out += b"b"

    def save(self, obj):
        if obj is None:
            self.out += b"N"
        elif isinstance(obj, bool):
            self._save_bool(obj)
        elif isinstance(obj, int):
            self._save_int(obj)
        elif isinstance(obj, float):
            self._save_float(obj)
        elif isinstance(obj, (str, bytes)):
            self._save_str(obj)
        elif isinstance(obj, tuple):
            self._save_tuple(obj)
        elif isinstance(obj, list):
            self._save_list(obj)
        elif isinstance(obj, dict):
            self._save_dict_items(list(obj.items()))
        elif isinstance(obj, Py2Dict):
            self._save_dict_items(obj.items)
        elif isinstance(obj, Global):
            self._save_global(obj)
        elif isinstance(obj, Py2Set):
            self._save_reduce(Global("__builtin__", "set"), (obj.items,), has_state=False)
        elif isinstance(obj, Py2Object):
            self._save_object(obj)
        elif isinstance(obj, np.ndarray):
            self._save_ndarray(obj)
        else:
            raise TypeError("py2_pickle cannot write %s" % type(obj).__name__)

    def dumps(self, obj):
        if self.protocol == 2:
            self.out += b"\x80\x02"
        self.save(obj)
        self.out += b"."
        return bytes(self.out)


def dumps(obj, protocol):
    return Py2Pickler(protocol).dumps(obj)


def dump(obj, path, protocol):
    with open(path, "wb") as f:
        f.write(dumps(obj, protocol))
