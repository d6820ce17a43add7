"""Writes into argv[1]: model.npz (a random 5-joint SMAL-format model with pose blendshapes),
fit.pkl (a SMAL fit {beta, pose, trans} in Python 2's protocol-2 opcodes, tests/model/py2_pickle.py),
fit_wrong.pkl (a fit with one joint too many) and expected.npy: the vertices that the LBS formula of
docs/formats/model.md gives, computed here with numpy independently of the C++ model code
(betas shorter than the model's are zero-padded)."""
import json
import os
import sys

import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "model"))
import numpy_lbs  # noqa: E402
import py2_pickle as p2  # noqa: E402

out = sys.argv[1]
rng = np.random.default_rng(7)
V, J, B = 30, 5, 3
parents = [-1, 0, 1, 1, 0]
v_template = rng.normal(size=(V, 3))
faces = np.array([[0, i, i + 1] for i in range(1, V - 1)], dtype=np.int32)
shapedirs = rng.normal(size=(V, 3, B)) * 0.1
posedirs = rng.normal(size=(V, 3, 9 * (J - 1))) * 0.02
reg = rng.uniform(size=(J, V))
reg /= reg.sum(1, keepdims=True)
weights = rng.uniform(size=(V, J))
weights /= weights.sum(1, keepdims=True)
kintree = np.array([[2**32 - 1] + parents[1:], list(range(J))], dtype=np.int64)
np.savez(os.path.join(out, "model.npz"), v_template=v_template, f=faces, shapedirs=shapedirs, posedirs=posedirs,
         J_regressor=reg, weights=weights, kintree_table=kintree,
         info=np.frombuffer(json.dumps({"format": "paw4d.model", "format_version": "1.0.0",
                                        "units": "source units"}).encode(), dtype=np.uint8))

beta = rng.normal(size=2)      # fewer than B: zero-padded
pose = rng.normal(size=J * 3) * 0.6
trans = np.array([0.3, -1.0, 4.0])
p2.dump(p2.Py2Dict([("beta", beta), ("pose", pose), ("trans", trans)]), os.path.join(out, "fit.pkl"), 2)
p2.dump(p2.Py2Dict([("beta", beta), ("pose", np.zeros(3 * (J + 1))), ("trans", trans)]),
        os.path.join(out, "fit_wrong.pkl"), 2)


verts, _ = numpy_lbs.lbs(v_template, shapedirs, posedirs, reg, weights, parents, beta, pose, trans)
np.save(os.path.join(out, "expected.npy"), verts)
