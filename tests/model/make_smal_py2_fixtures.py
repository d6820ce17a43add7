"""Writes SMAL-family pickles in the exact shape of the real Python 2 files (py2_pickle.py) into
argv[1] at protocol argv[2], plus expected.npz with the arrays they hold:

  model35.pkl   35-joint SMAL (my_smpl_00781_4_all layout): v_template, shapedirs, J as chumpy
                Ch with a _dirty_vars set, J_regressor scipy.sparse.csc, posedirs Fortran-ordered,
                f uint32, kintree_table int64 with the root's parent 2^32-1, bs_style/bs_type
  model33.pkl   SMAL CVPR 2017 layout (33 joints, 41 betas)
  plus.pkl      SMAL+ (35 joints, 145 betas)     hsmal.pkl   hSMAL (36 joints, 9 betas)
  data_cvpr.pkl smal_CVPR2017_data.pkl: cluster_means (5, B), cluster_cov (list of 5), toys_betas
  data_00781.pkl my_smpl_data_00781_4_all.pkl: + eigenvalues, shape_space_std
  prior102.pkl  SMALR pose prior: pic = Ch(cholesky(inverse covariance)), mean_pose (102,)
  prior105.pkl  the same over all 105 dims, with an older chumpy Ch holding 'x' only
  fit.pkl       SMAL fit {beta (5,), pose (105,), trans (3,)}
  uv.pkl        UV layout {vt, ft}
  evil.pkl      a dict whose value calls posix.system      evil_set.pkl  a set holding an object
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import py2_pickle as p2  # noqa: E402

out, protocol = sys.argv[1], int(sys.argv[2])
rng = np.random.default_rng(16)
PARENTS35 = [-1, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 6, 11, 12, 13, 6, 15, 0, 17, 18, 19, 0, 21, 22, 23,
             0, 25, 26, 27, 28, 29, 30, 16, 16, 16]


def parents_for(num_joints):
    if num_joints <= 35:
        return PARENTS35[:num_joints]
    return PARENTS35 + [16] * (num_joints - 35)


def model_arrays(num_vertices, num_joints, num_betas):
    v = rng.normal(size=(num_vertices, 3))
    f = np.array([[0, i, i + 1] for i in range(1, num_vertices - 1)], dtype=np.uint32)
    shapedirs = rng.normal(size=(num_vertices, 3, num_betas)) * 0.1
    posedirs = np.asfortranarray(rng.normal(size=(num_vertices, 3, 9 * (num_joints - 1))) * 0.01)
    reg = np.zeros((num_joints, num_vertices))
    for k in range(num_joints):
        idx = rng.choice(num_vertices, 4, replace=False)
        w = rng.uniform(0.2, 1.0, 4)
        reg[k, idx] = w / w.sum()
    weights = rng.uniform(0, 1, (num_vertices, num_joints)) * (rng.uniform(0, 1, (num_vertices, num_joints)) > 0.8)
    weights[:, 0] += 0.01
    weights /= weights.sum(1, keepdims=True)
    parents = parents_for(num_joints)
    kintree = np.array([[2**32 - 1] + parents[1:], list(range(num_joints))], dtype=np.int64)
    return dict(v=v, f=f, shapedirs=shapedirs, posedirs=posedirs, reg=reg, weights=weights,
                kintree=kintree, parents=np.array(parents))


def model_pickle(a):
    # Key order as a Python 2 dict of these names iterates; only the content matters to readers.
    return p2.Py2Dict([
        ("f", a["f"]), ("J_regressor", p2.scipy_csc(a["reg"])), ("kintree_table", a["kintree"]),
        ("J", p2.chumpy_ch(a["reg"].dot(a["v"]))), ("weights", a["weights"]), ("posedirs", a["posedirs"]),
        ("bs_type", "lrotmin"), ("v_template", p2.chumpy_ch(a["v"])), ("shapedirs", p2.chumpy_ch(a["shapedirs"])),
        ("bs_style", "lbs")])


def write(name, obj):
    p2.dump(obj, os.path.join(out, name), protocol)


m35 = model_arrays(50, 35, 7)
write("model35.pkl", model_pickle(m35))
write("model33.pkl", model_pickle(model_arrays(40, 33, 41)))
write("plus.pkl", model_pickle(model_arrays(40, 35, 145)))
write("hsmal.pkl", model_pickle(model_arrays(40, 36, 9)))

means = rng.normal(size=(5, 6))  # fewer coefficients than the model: zero-padded presets
covs = [np.eye(6) * (k + 1) for k in range(5)]
write("data_cvpr.pkl", p2.Py2Dict([("cluster_means", means), ("cluster_cov", covs),
                                   ("toys_betas", rng.normal(size=(4, 6)))]))
write("data_00781.pkl", p2.Py2Dict([("eigenvalues", np.linspace(3.0, 0.1, 6)), ("cluster_cov", covs),
                                    ("cluster_means", means), ("shape_space_std", np.linspace(1.5, 0.2, 6))]))


def prior(dims, dirty_vars):
    samples = rng.normal(size=(400, dims)) * rng.uniform(0.05, 0.5, dims)
    cov = np.cov(samples.T) + 1e-5 * np.eye(dims)
    pic = np.linalg.cholesky(np.linalg.inv(cov))
    return cov, samples.mean(0), p2.Py2Dict([("pic", p2.chumpy_ch(pic, dirty_vars)), ("mean_pose", samples.mean(0))])


cov102, mean102, prior102 = prior(102, True)
write("prior102.pkl", prior102)
cov105, mean105, prior105 = prior(105, False)
write("prior105.pkl", prior105)

fit_beta = rng.normal(size=5)
fit_pose = rng.normal(size=105) * 0.3
fit_trans = np.array([0.1, -0.2, 2.5])
write("fit.pkl", p2.Py2Dict([("beta", fit_beta), ("pose", fit_pose), ("trans", fit_trans)]))
write("uv.pkl", p2.Py2Dict([("vt", rng.uniform(size=(60, 2))), ("ft", np.arange(12).reshape(4, 3))]))

np.savez(os.path.join(out, "expected.npz"), v_template=m35["v"], shapedirs=m35["shapedirs"],
         posedirs=np.ascontiguousarray(m35["posedirs"]), J_regressor=m35["reg"], weights=m35["weights"],
         parents=m35["parents"], f=m35["f"].astype(np.int64), presets=means,
         prior102_cov=cov102, prior102_mean=mean102, prior105_cov=cov105, prior105_mean=mean105,
         fit_beta=fit_beta, fit_pose=fit_pose, fit_trans=fit_trans)

# Hostile files, in the same opcode dialect: a REDUCE of posix.system, and a set that would hold
# an arbitrary object.
pwned = os.path.join(out, "pwned").encode("latin1")
if protocol == 0:
    evil = b"(dp0\nS'v_template'\np1\ncposix\nsystem\np2\n(S'touch " + pwned + b"'\np3\ntp4\nRp5\ns."
    evil_set = (b"(dp0\nS'_dirty_vars'\np1\nc__builtin__\nset\np2\n((lp3\nccopy_reg\n_reconstructor\np4\n"
                b"(cchumpy.ch\nCh\np5\nc__builtin__\nobject\np6\nNtp7\nRp8\natp9\nRp10\ns.")
else:
    cmd = b"touch " + pwned
    evil = (b"\x80\x02}q\x00U\nv_templateq\x01cposix\nsystem\nq\x02U" + bytes([len(cmd)]) + cmd +
            b"q\x03\x85q\x04Rq\x05s.")
    evil_set = (b"\x80\x02}q\x00U\x0b_dirty_varsq\x01c__builtin__\nset\nq\x02]q\x03cchumpy.ch\nCh\nq\x04)"
                b"\x81q\x05a\x85q\x06Rq\x07s.")
with open(os.path.join(out, "evil.pkl"), "wb") as fh:
    fh.write(evil)
with open(os.path.join(out, "evil_set.pkl"), "wb") as fh:
    fh.write(evil_set)
