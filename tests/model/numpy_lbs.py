"""Linear blend skinning as docs/formats/model.md writes it, in plain numpy, for tests that
check the C++ model code against an independent implementation."""
import numpy as np


def rodrigues(r):
    angle = np.linalg.norm(r)
    if angle < 1e-12:
        return np.eye(3)
    k = r / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K.dot(K)


def lbs(v_template, shapedirs, posedirs, reg, weights, parents, betas, pose, trans):
    """Posed vertices and joints (bone origins): betas zero-padded to the model's count, pose
    (J, 3) axis-angle with row 0 the global orientation, trans added last."""
    B = shapedirs.shape[2]
    b = np.zeros(B)
    b[:len(betas)] = betas
    J = len(parents)
    pose = np.asarray(pose).reshape(J, 3)
    v_shaped = v_template + shapedirs.dot(b)
    J_rest = reg.dot(v_shaped)
    R = [rodrigues(pose[k]) for k in range(J)]
    v_posed = v_shaped
    if posedirs is not None:
        v_posed = v_shaped + posedirs.dot(np.concatenate([(R[k] - np.eye(3)).ravel() for k in range(1, J)]))
    G = [None] * J
    for k in range(J):
        local = np.eye(4)
        local[:3, :3] = R[k]
        local[:3, 3] = J_rest[k] - (J_rest[parents[k]] if k else 0)
        G[k] = local if k == 0 else G[parents[k]].dot(local)
    verts = np.zeros_like(v_posed)
    for k in range(J):
        verts += weights[:, k:k + 1] * ((v_posed - J_rest[k]).dot(G[k][:3, :3].T) + G[k][:3, 3])
    joints = np.array([G[k][:3, 3] for k in range(J)])
    return verts + trans, joints + trans
