"""MS-SSIM and GMSD as defined by piq (photosynthesis-team/piq: piq/ms_ssim.py, piq/ssim.py,
piq/gmsd.py, piq/functional/{filters,base,colour_conversion}.py), written out again in numpy
float64 from those definitions, independently of paw4d's C++ kernels and of
tests/eval/image_metrics_reference.h. Used by tests/eval/python_crosscheck_test.cc.

Usage: piq_reference.py DIR  -- reads DIR/piq_pairs.json ({"pairs": [[pred.npy, gt.npy], ...]},
images (H, W, 3) uint8 in RGB order or (H, W) uint8) and writes DIR/piq_out.json
({"ms_ssim": [...], "gmsd": [...]}, null where piq raises for a too small image).

The definitions, per piq (defaults: data_range = 1 after dividing 8-bit values by 255):
- Gaussian window: 11 × 11, coordinates k − 5, exp(−(x² + y²) / (2 · 1.5²)), normalised to sum 1.
- SSIM per channel: "valid" cross-correlation (no padding) of x, y, x², y², xy with the window;
  σ² = E[x²] − μ², c1 = 0.01², c2 = 0.03²; cs = (2σxy + c2) / (σx² + σy² + c2),
  ssim = (2μxμy + c1) / (μx² + μy² + c1) · cs; both averaged over the valid map.
- MS-SSIM: scale weights (0.0448, 0.2856, 0.3001, 0.2363, 0.1333); images need sides
  ≥ (11 − 1) · 2⁴ + 1 = 161; before scales 2..5: p = max(H mod 2, W mod 2), *replicate* padding of
  p rows on top and p columns on the left, then 2 × 2 average pooling with stride 2 (floor: an odd
  remainder row / column is dropped); values = cs of scales 1..4 and ssim of scale 5, relu,
  product of value ** weight, mean over channels.
- GMSD: 8-bit / 255; RGB → the Y row of piq's rgb2yiq, Y = 0.299 R + 0.587 G + 0.114 B (one
  channel images are used as they are); zero padding of max(H mod 2, W mod 2) at the bottom and
  right; 2 × 2 average pooling, stride 2; gradient magnitude sqrt(gx² + gy²) of the
  cross-correlation with Prewitt [[-1, 0, 1]] × 3 rows / 3 and its transpose, zero padding 1;
  GMS = (2 m_p m_g + t) / (m_p² + m_g² + t), t = 170 / 255²; score = sqrt(mean((GMS − mean)²)).
"""
import json
import sys

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

SCALE_WEIGHTS = np.array([0.0448, 0.2856, 0.3001, 0.2363, 0.1333])
K1, K2 = 0.01, 0.03
GMSD_T = 170.0 / 255.0 ** 2


def gaussian_window(size=11, sigma=1.5):
    coords = np.arange(size, dtype=np.float64) - (size - 1) / 2.0
    g = coords ** 2
    g = np.exp(-(g[None, :] + g[:, None]) / (2 * sigma ** 2))
    return g / g.sum()


def correlate_valid(image, kernel):
    """Cross-correlation without padding (torch conv2d, padding=0)."""
    windows = sliding_window_view(image, kernel.shape)
    return np.einsum("ijkl,kl->ij", windows, kernel)


def correlate_zero_padded(image, kernel):
    """Cross-correlation with zero padding kernel_size // 2 (torch conv2d, padding=1)."""
    r = kernel.shape[0] // 2
    return correlate_valid(np.pad(image, r, mode="constant"), kernel)


def ssim_and_cs(x, y):
    """(ssim, cs) of one channel, values in [0, 1]."""
    w = gaussian_window()
    c1, c2 = K1 ** 2, K2 ** 2
    mu_x, mu_y = correlate_valid(x, w), correlate_valid(y, w)
    var_x = correlate_valid(x * x, w) - mu_x ** 2
    var_y = correlate_valid(y * y, w) - mu_y ** 2
    cov = correlate_valid(x * y, w) - mu_x * mu_y
    cs_map = (2 * cov + c2) / (var_x + var_y + c2)
    ssim_map = (2 * mu_x * mu_y + c1) / (mu_x ** 2 + mu_y ** 2 + c1) * cs_map
    return ssim_map.mean(), cs_map.mean()


def downsample_ms_ssim(x):
    """piq's MS-SSIM step: replicate-pad p on top and left, p = max(H mod 2, W mod 2), 2 × 2 mean."""
    p = max(x.shape[0] % 2, x.shape[1] % 2)
    x = np.pad(x, ((p, 0), (p, 0)), mode="edge")
    return average_pool2(x)


def average_pool2(x):
    h, w = x.shape[0] // 2 * 2, x.shape[1] // 2 * 2
    return x[:h, :w].reshape(h // 2, 2, w // 2, 2).mean(axis=(1, 3))


def channels(image):
    x = image.astype(np.float64) / 255.0
    return [x] if x.ndim == 2 else [x[..., k] for k in range(x.shape[2])]


def ms_ssim(pred, gt):
    levels = len(SCALE_WEIGHTS)
    if min(pred.shape[:2]) < (11 - 1) * 2 ** (levels - 1) + 1:
        return None  # piq raises ValueError
    per_channel = []
    for x, y in zip(channels(pred), channels(gt)):
        values = []
        for level in range(levels):
            if level > 0:
                x, y = downsample_ms_ssim(x), downsample_ms_ssim(y)
            s, cs = ssim_and_cs(x, y)
            values.append(s if level == levels - 1 else cs)
        values = np.maximum(np.array(values), 0.0)
        per_channel.append(np.prod(values ** SCALE_WEIGHTS))
    return float(np.mean(per_channel))


def luminance(image):
    x = image.astype(np.float64) / 255.0
    if x.ndim == 2:
        return x
    return 0.299 * x[..., 0] + 0.587 * x[..., 1] + 0.114 * x[..., 2]


def gmsd(pred, gt):
    def prepare(image):
        y = luminance(image)
        pad = max(y.shape[0] % 2, y.shape[1] % 2)
        return average_pool2(np.pad(y, ((0, pad), (0, pad)), mode="constant"))

    prewitt_x = np.array([[-1.0, 0.0, 1.0]] * 3) / 3.0

    def magnitude(y):
        gx, gy = correlate_zero_padded(y, prewitt_x), correlate_zero_padded(y, prewitt_x.T)
        return np.sqrt(gx ** 2 + gy ** 2)

    mp, mg = magnitude(prepare(pred)), magnitude(prepare(gt))
    gms = (2 * mp * mg + GMSD_T) / (mp ** 2 + mg ** 2 + GMSD_T)
    return float(np.sqrt(np.mean((gms - gms.mean()) ** 2)))


def main(folder):
    with open(folder + "/piq_pairs.json") as f:
        pairs = json.load(f)["pairs"]
    out = {"ms_ssim": [], "gmsd": []}
    for pred_file, gt_file in pairs:
        pred, gt = np.load(folder + "/" + pred_file), np.load(folder + "/" + gt_file)
        out["ms_ssim"].append(ms_ssim(pred, gt))
        out["gmsd"].append(gmsd(pred, gt))
    with open(folder + "/piq_out.json", "w") as f:
        json.dump(out, f)


if __name__ == "__main__":
    main(sys.argv[1])
