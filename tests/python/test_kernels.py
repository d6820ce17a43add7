"""paw4d's metric kernels against independent code (scipy, skimage, numpy, closed forms), the
GIL release, the thread limit and bad inputs."""
import threading
import sys

import numpy as np
import pytest
from scipy.spatial import cKDTree
from skimage.metrics import peak_signal_noise_ratio, structural_similarity

import paw4d
from paw4d_fixture import icosphere


def box(lo, hi):
    """Closed outward-oriented axis-aligned box (vertices (8, 3), faces (12, 3))."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    v = np.array([[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1]) for x in (lo[0], hi[0])])
    f = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7],
                  [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]], np.int32)
    return v, f


@pytest.fixture()
def clouds():
    rng = np.random.default_rng(7)
    return rng.normal(size=(3000, 3)), rng.normal(size=(2500, 3)) * 1.1 + 0.05


@pytest.fixture()
def images():
    rng = np.random.default_rng(3)
    a = rng.integers(0, 256, (180, 200, 3), dtype=np.uint8)
    noise = rng.integers(-30, 31, a.shape)
    b = np.clip(a.astype(int) + noise, 0, 255).astype(np.uint8)
    return a, b


def test_chamfer_equals_scipy_ckdtree(clouds):
    p, g = clouds
    d_pg, d_gp = cKDTree(g).query(p)[0], cKDTree(p).query(g)[0]
    r = paw4d.chamfer(p, g)
    assert r["accuracy"] == pytest.approx(d_pg.mean(), rel=1e-12)
    assert r["completeness"] == pytest.approx(d_gp.mean(), rel=1e-12)
    assert r["chamfer"] == pytest.approx((d_pg.mean() + d_gp.mean()) / 2, rel=1e-12)
    assert r["chamfer_sq"] == pytest.approx((d_pg ** 2).mean() + (d_gp ** 2).mean(), rel=1e-12)
    assert r["thresholds"] == [0.01, 0.02, 0.05] == paw4d.fscore_thresholds()
    for tau, f in zip(r["thresholds"], r["fscore"]):
        precision, recall = (d_pg < tau).mean(), (d_gp < tau).mean()
        expected = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
        assert f == pytest.approx(expected, abs=1e-15)


def test_fscore_equals_numpy(clouds):
    p, g = clouds
    d_pg, d_gp = cKDTree(g).query(p)[0], cKDTree(p).query(g)[0]
    precision, recall = (d_pg < 0.2).mean(), (d_gp < 0.2).mean()
    assert paw4d.fscore(p, g, 0.2) == pytest.approx(2 * precision * recall / (precision + recall), abs=1e-15)
    assert paw4d.fscore(p, p, 1e-9) == 1.0


def test_sample_surface_lies_on_the_mesh_and_is_seeded():
    v, f = icosphere(0.5, 3)
    s = paw4d.sample_surface(v, f, 5000, seed=3)
    assert s.shape == (5000, 3) and s.dtype == np.float64
    r = np.linalg.norm(s, axis=1)
    assert r.max() <= 0.5 + 1e-12 and r.min() > 0.5 * 0.98  # on the flat facets of the sphere
    assert np.array_equal(s, paw4d.sample_surface(v, f, 5000, seed=3))
    assert not np.array_equal(s, paw4d.sample_surface(v, f, 5000, seed=4))


def test_iou3d_of_offset_boxes_is_the_closed_form():
    pv, pf = box([0, 0, 0], [1, 1, 1])
    gv, gf = box([0.5, 0, 0], [1.5, 1, 1])
    r = paw4d.iou3d(pv, pf, gv, gf, voxel_size=0.1)
    assert (r["intersection"], r["union"]) == (500, 1500)
    assert r["iou3d"] == pytest.approx(1 / 3, abs=1e-15)
    assert r["pred_method"] == r["gt_method"] == "ray_crossing"
    assert paw4d.iou3d(pv, pf, pv, pf)["iou3d"] == 1.0
    # the protocol's relative voxel: 1/128 of the GT diagonal
    assert paw4d.iou3d(pv, pf, gv, gf)["voxel_size"] == pytest.approx(np.sqrt(3) / 128, rel=1e-15)


def test_mask_iou_equals_numpy():
    rng = np.random.default_rng(1)
    a, b = rng.random((50, 60)) > 0.5, rng.random((50, 60)) > 0.3
    assert paw4d.iou(a, b) == pytest.approx((a & b).sum() / (a | b).sum(), abs=1e-15)
    assert paw4d.iou(a.astype(np.uint8) * 255, b.astype(np.uint8) * 255) == paw4d.iou(a, b)
    assert paw4d.iou(np.zeros((4, 4), bool), np.zeros((4, 4), bool)) == 1.0


def test_psnr_equals_skimage_and_masked_numpy(images):
    a, b = images
    assert paw4d.psnr(b, a) == pytest.approx(peak_signal_noise_ratio(a, b, data_range=255), rel=1e-12)
    mask = np.zeros(a.shape[:2], bool)
    mask[20:90, 30:150] = True
    mse = ((a[mask].astype(float) - b[mask]) ** 2).mean()
    assert paw4d.psnr(b, a, mask) == pytest.approx(10 * np.log10(255 ** 2 / mse), rel=1e-12)
    assert paw4d.psnr(a, a) == 100.0


def test_ssim_equals_skimage(images):
    a, b = images
    expected = structural_similarity(a, b, channel_axis=2, gaussian_weights=True, sigma=1.5,
                                     use_sample_covariance=False, data_range=255)
    assert paw4d.ssim(b, a) == pytest.approx(expected, rel=1e-6)
    grey = structural_similarity(a[..., 0], b[..., 0], gaussian_weights=True, sigma=1.5,
                                 use_sample_covariance=False, data_range=255)
    assert paw4d.ssim(b[..., 0].copy(), a[..., 0].copy()) == pytest.approx(grey, rel=1e-6)


def test_ms_ssim_and_gmsd_identity_and_order(images):
    a, b = images
    assert paw4d.ms_ssim(a, a) == pytest.approx(1.0, abs=1e-12)
    assert paw4d.gmsd(a, a) == pytest.approx(0.0, abs=1e-12)
    worse = np.clip(a.astype(int) + np.random.default_rng(5).integers(-90, 91, a.shape), 0, 255).astype(np.uint8)
    assert paw4d.ms_ssim(worse, a) < paw4d.ms_ssim(b, a) < 1
    assert paw4d.gmsd(worse, a) > paw4d.gmsd(b, a) > 0
    assert np.isnan(paw4d.ms_ssim(a[:100, :100].copy(), b[:100, :100].copy()))  # a side <= 160 px


def gmsd_numpy(pred, gt):
    """piq.gmsd's formula (docs/metrics.md) in numpy, RGB inputs."""
    from scipy.ndimage import correlate

    def luminance(x):
        x = x.astype(np.float64) / 255
        y = 0.299 * x[..., 0] + 0.587 * x[..., 1] + 0.114 * x[..., 2]
        pad = max(y.shape[0] % 2, y.shape[1] % 2)
        y = np.pad(y, ((0, pad), (0, pad)))
        h, w = y.shape[0] // 2 * 2, y.shape[1] // 2 * 2
        return y[:h, :w].reshape(h // 2, 2, w // 2, 2).mean(axis=(1, 3))

    kx = np.array([[1, 0, -1], [1, 0, -1], [1, 0, -1]]) / 3.0
    def magnitude(y):
        gx = correlate(y, kx, mode="constant")
        gy = correlate(y, kx.T, mode="constant")
        return np.sqrt(gx ** 2 + gy ** 2)

    mp, mg = magnitude(luminance(pred)), magnitude(luminance(gt))
    c = 170 / 255 ** 2
    return ((2 * mp * mg + c) / (mp ** 2 + mg ** 2 + c)).std()


def test_gmsd_equals_numpy_formula_on_rgb(images):
    a, b = images
    assert paw4d.gmsd(b, a) == pytest.approx(gmsd_numpy(b, a), rel=1e-6)


def umeyama_evo(src, dst, with_scale=True):
    """evo.core.geometry.umeyama_alignment's formula on (N, 3) rows."""
    x, y = src.T, dst.T
    mx, my = x.mean(axis=1), y.mean(axis=1)
    sigma_x = ((x - mx[:, None]) ** 2).sum(axis=0).mean()
    cov = (y - my[:, None]) @ (x - mx[:, None]).T / x.shape[1]
    u, d, vt = np.linalg.svd(cov)
    s = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[2, 2] = -1
    r = u @ s @ vt
    c = np.trace(np.diag(d) @ s) / sigma_x if with_scale else 1.0
    return c, r, my - c * r @ mx


def test_umeyama_equals_evo_formula_and_recovers_a_similarity():
    rng = np.random.default_rng(11)
    src = rng.normal(size=(40, 3))
    angle = 0.7
    rot = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    dst = 1.7 * src @ rot.T + [0.3, -2, 1] + rng.normal(scale=0.01, size=src.shape)
    scale, r, t = paw4d.umeyama(src, dst)
    c, r_evo, t_evo = umeyama_evo(src, dst)
    assert scale == pytest.approx(c, rel=1e-12)
    np.testing.assert_allclose(r, r_evo, atol=1e-12)
    np.testing.assert_allclose(t, t_evo, atol=1e-12)
    s3, r3, t3 = paw4d.umeyama(src, dst, mode="se3")
    c3, r3_evo, t3_evo = umeyama_evo(src, dst, with_scale=False)
    assert s3 == 1.0
    np.testing.assert_allclose(r3, r3_evo, atol=1e-12)
    np.testing.assert_allclose(t3, t3_evo, atol=1e-12)
    assert scale == pytest.approx(1.7, rel=1e-2)


def test_pa_mpjpe_in_millimetres():
    rng = np.random.default_rng(2)
    gt = rng.normal(size=(35, 3))
    pred = 0.5 * gt @ np.linalg.qr(rng.normal(size=(3, 3)))[0].T + 4.0
    noisy = pred + rng.normal(scale=0.01, size=pred.shape)
    c, r, t = umeyama_evo(noisy, gt)
    expected = np.linalg.norm(c * noisy @ r.T + t - gt, axis=1).mean() * 1000
    assert paw4d.pa_mpjpe(noisy, gt) == pytest.approx(expected, rel=1e-10)
    batch = paw4d.pa_mpjpe(np.stack([noisy, gt]), np.stack([gt, gt]))
    assert batch.shape == (2,) and batch[0] == pytest.approx(expected, rel=1e-10) and batch[1] < 1e-9


def test_trajectory_errors_equal_numpy_statistics():
    rng = np.random.default_rng(4)
    gt = np.cumsum(rng.normal(size=(50, 3)), axis=0)
    pred = 0.8 * gt + [1, 2, 3] + rng.normal(scale=0.05, size=gt.shape)
    r = paw4d.trajectory_errors(pred, gt, align="sim3", fps=24)
    c, rot, t = umeyama_evo(pred, gt)
    e = np.linalg.norm(c * pred @ rot.T + t - gt, axis=1)
    np.testing.assert_allclose(r["errors"], e, rtol=1e-10)
    for key, value in {"rmse": np.sqrt((e ** 2).mean()), "mean": e.mean(), "median": np.median(e), "std": e.std(),
                       "min": e.min(), "max": e.max(), "sse": (e ** 2).sum()}.items():
        assert r[key] == pytest.approx(value, rel=1e-10), key
    jerk = pred[3:] - 3 * pred[2:-1] + 3 * pred[1:-2] - pred[:-3]
    assert r["jitter"] == pytest.approx(np.linalg.norm(jerk, axis=1).mean() * 24 ** 3, rel=1e-10)


def test_long_calls_release_the_gil():
    # With a long switch interval a thread keeps the GIL unless C++ releases it: the main thread
    # can only wake while the kernel still runs if the kernel released the GIL.
    rng = np.random.default_rng(0)
    p, g = rng.normal(size=(400000, 3)), rng.normal(size=(400000, 3))
    started, finished = threading.Event(), []
    def work():
        started.set()
        paw4d.chamfer(p, g)
        finished.append(True)
    old = sys.getswitchinterval()
    sys.setswitchinterval(30.0)
    try:
        thread = threading.Thread(target=work)
        thread.start()
        started.wait()
        running_while_main_ran = not finished
        thread.join()
    finally:
        sys.setswitchinterval(old)
    assert running_while_main_ran


def test_thread_limit_is_honoured_and_does_not_change_results(clouds):
    p, g = clouds
    default = paw4d.get_num_threads()
    try:
        paw4d.set_num_threads(1)
        assert paw4d.get_num_threads() == 1
        one = paw4d.chamfer(p, g)
    finally:
        paw4d.set_num_threads(0)
    assert paw4d.get_num_threads() == default
    assert paw4d.chamfer(p, g) == one
    with pytest.raises(paw4d.InvalidValueError):
        paw4d.set_num_threads(-1)


@pytest.mark.parametrize("call, fragment", [
    (lambda: paw4d.chamfer(np.zeros((5, 2)), np.zeros((5, 3))), "expected (N, 3)"),
    (lambda: paw4d.chamfer(np.zeros((0, 3)), np.zeros((5, 3))), "no points"),
    (lambda: paw4d.chamfer(np.full((5, 3), np.nan), np.zeros((5, 3))), "NaN"),
    (lambda: paw4d.chamfer(np.array([["a", "b", "c"]]), np.zeros((5, 3))), "not a real number type"),
    (lambda: paw4d.chamfer(None, np.zeros((5, 3))), "got None"),
    (lambda: paw4d.chamfer(np.zeros((5, 3)), np.zeros((5, 3)), thresholds=[-1.0]), "positive"),
    (lambda: paw4d.iou3d(*box([0, 0, 0], [1, 1, 1]), np.zeros((8, 3)), np.full((12, 3), 8)), "outside [0, 8)"),
    (lambda: paw4d.iou3d(*box([0, 0, 0], [1, 1, 1]), *box([0, 0, 0], [1, 1, 1]), voxel_size=-1), "voxel_size"),
    (lambda: paw4d.iou3d(np.zeros((3, 3)), np.zeros((1, 3)), np.zeros((3, 3)), np.zeros((1, 3)),
                         voxel_size=0.1), "integer"),
    (lambda: paw4d.ssim(np.zeros((20, 20, 3)), np.zeros((20, 20, 3))), "expected uint8"),
    (lambda: paw4d.ssim(np.zeros((20, 20, 3), np.uint8), np.zeros((20, 21, 3), np.uint8)), "differ"),
    (lambda: paw4d.psnr(np.zeros((20, 20, 2), np.uint8), np.zeros((20, 20, 2), np.uint8)), "expected (H, W, 3)"),
    (lambda: paw4d.iou(np.zeros((3, 3), np.float32), np.zeros((3, 3), bool)), "bool or uint8"),
    (lambda: paw4d.iou(np.zeros((0, 0), bool), np.zeros((0, 0), bool)), "no pixels"),
    (lambda: paw4d.ssim(np.zeros((0, 4, 3), np.uint8), np.zeros((0, 4, 3), np.uint8)), "no pixels"),
    (lambda: paw4d.chamfer(np.ones((3, 3), bool), np.zeros((5, 3))), "not a real number type"),
    (lambda: paw4d.umeyama(np.zeros((4, 3)), np.zeros((5, 3))), "must correspond"),
    (lambda: paw4d.umeyama(np.zeros((2, 3)), np.zeros((2, 3))), "at least 3"),
    (lambda: paw4d.umeyama(np.zeros((4, 3)), np.zeros((4, 3)), mode="affine"), "unknown alignment"),
    (lambda: paw4d.sample_surface(np.zeros((3, 3)), np.array([[0, 1, 2]]), 10), "area"),
])
def test_bad_inputs_raise_paw4d_errors_with_one_line(call, fragment):
    with pytest.raises(paw4d.Error) as info:
        call()
    message = str(info.value)
    assert fragment in message and "\n" not in message
    assert isinstance(info.value, ValueError)


def test_missing_file_raises_io_error_naming_it(tmp_path):
    missing = tmp_path / "nothing.ply"
    with pytest.raises(paw4d.IoError) as info:
        paw4d.read_mesh(missing)
    assert str(missing) in str(info.value) and info.value.file == str(missing)
    assert isinstance(info.value, OSError)
