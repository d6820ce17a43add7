"""The package itself: help(paw4d) complete, stubs shipped, `cmake --install` gives an importable package."""
import os
import pydoc
import shutil
import subprocess
import sys

import pytest

import paw4d

UNITS = {"chamfer": "metres", "fscore": "threshold", "sample_surface": "m", "iou3d": "metres", "iou": "[0, 1]",
         "psnr": "dB", "ssim": "unitless", "ms_ssim": "unitless", "gmsd": "unitless", "umeyama": "metres",
         "pa_mpjpe": "millimetres", "trajectory_errors": "metres", "evaluate": "metres", "read_depth": "metres",
         "rasterize": "metres"}


def test_help_lists_every_public_function_with_its_units():
    text = pydoc.render_doc(paw4d, renderer=pydoc.plaintext)
    for name in paw4d.__all__:
        assert name in text, name
        assert getattr(paw4d, name).__doc__, f"{name} has no docstring"
    for name, unit in UNITS.items():
        assert unit in getattr(paw4d, name).__doc__, f"{name}: no '{unit}' in its docstring"


def test_stubs_ship_next_to_the_extension():
    folder = os.path.dirname(paw4d.__file__)
    assert os.path.isfile(os.path.join(folder, "_paw4d.pyi")) and os.path.isfile(os.path.join(folder, "py.typed"))
    stub = open(os.path.join(folder, "_paw4d.pyi")).read()
    for name in ("chamfer", "iou3d", "ssim", "umeyama", "trajectory_errors", "read_depth", "rasterize"):
        assert f"def {name}(" in stub, name


def test_cmake_install_gives_an_importable_package(tmp_path):
    build, relative = os.environ.get("PAW4D_BINARY_DIR"), os.environ.get("PAW4D_PYTHON_INSTALL_DIR")
    if not build or not relative or not shutil.which("cmake"):
        pytest.skip("run through ctest (PAW4D_BINARY_DIR, PAW4D_PYTHON_INSTALL_DIR)")
    prefix = tmp_path / "prefix"
    subprocess.run(["cmake", "--install", build, "--component", "python", "--prefix", str(prefix)], check=True, capture_output=True)
    site = prefix / relative
    code = "import paw4d, numpy; print(paw4d.__file__); print(paw4d.iou(numpy.ones((2, 2), bool), numpy.ones((2, 2), bool)))"
    env = dict(os.environ, PYTHONPATH=str(site))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True).stdout
    assert out.splitlines() == [str(site / "paw4d" / "__init__.py"), "1.0"]
