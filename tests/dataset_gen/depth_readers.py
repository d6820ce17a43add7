"""Reads a PAW4D depth EXR the way a Python user would, with packaged readers independent of
PAW4D's C++ OpenEXR code, and writes what each returned as raw little-endian float32 (H x W)
for the C++ test to compare with core ReadExr:

    /usr/bin/python3 depth_readers.py DEPTH.exr OUT_PREFIX
        -> OUT_PREFIX.cv2.f32      cv2.imread(path, cv2.IMREAD_UNCHANGED)   (Debian python3-opencv)
        -> OUT_PREFIX.imageio.f32  imageio.imread(path) (FreeImage plugin) (python3-imageio, libfreeimage3)

Exit 3 when a reader returns nothing or not a single float32 channel (printed on stderr)."""
import sys

import cv2
import imageio
import numpy as np


def check(name, image):
    if image is None:
        sys.exit(f"{name}: returned None")
    image = np.asarray(image)
    if image.ndim != 2 or image.dtype != np.float32:
        print(f"{name}: expected one float32 channel, got shape {image.shape} dtype {image.dtype}", file=sys.stderr)
        sys.exit(3)
    return image


def main():
    path, prefix = sys.argv[1], sys.argv[2]
    by_cv2 = check("cv2", cv2.imread(path, cv2.IMREAD_UNCHANGED))
    by_cv2.astype("<f4").tofile(prefix + ".cv2.f32")
    by_imageio = check("imageio", imageio.imread(path))
    by_imageio.astype("<f4").tofile(prefix + ".imageio.f32")
    print(f"{path}: {by_cv2.shape[1]}x{by_cv2.shape[0]}, cv2 max {float(by_cv2.max())}, imageio max {float(by_imageio.max())}")


main()
