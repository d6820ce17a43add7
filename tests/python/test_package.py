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


def _pybind_parameters(function) -> list:
    """Parameter names of a pybind11 function from its signature line 'name(a: T, b: T = x) -> R'."""
    line = function.__doc__.splitlines()[0]
    inside = line[line.index("(") + 1:line.rindex(") ->")]
    names, depth, current = [], 0, ""
    for char in inside + ",":
        depth += char in "([{" and 1 or 0
        depth -= char in ")]}" and 1 or 0
        if char == "," and depth == 0:
            if current.strip():
                names.append(current.split(":")[0].strip())
            current = ""
        else:
            current += char
    return names


def test_stubs_match_the_extension_signatures():
    import ast
    stub_path = os.path.join(os.path.dirname(paw4d.__file__), "_paw4d.pyi")
    tree = ast.parse(open(stub_path).read())
    stubbed = {node.name: [a.arg for a in node.args.args] for node in tree.body if isinstance(node, ast.FunctionDef)}
    extension = {name: getattr(paw4d._paw4d, name) for name in dir(paw4d._paw4d)
                 if type(getattr(paw4d._paw4d, name)).__name__ == "builtin_function_or_method"}
    assert set(stubbed) == set(extension), set(stubbed) ^ set(extension)
    for name, function in extension.items():
        assert stubbed[name] == _pybind_parameters(function), name
    classes = {node.name for node in tree.body if isinstance(node, ast.ClassDef)}
    for name in dir(paw4d._paw4d):
        if isinstance(getattr(paw4d._paw4d, name), type):
            assert name in classes, f"{name} has no stub"


def test_every_public_function_of_help_states_its_units_or_that_it_has_none():
    # help(paw4d) shows each function's docstring: each must name the units of what it takes or
    # returns (metres, pixels, dB, mm, ...) or say that the value is unitless / a count / a file.
    words = ("metre", " m ", " m,", " m)", "[m]", "m^2", "pixel", "[px]", "dB", "millimetre", "unitless",
             "[0, 1]", "radian", "thread", "file", "directory", "version", "format")
    text = pydoc.render_doc(paw4d, renderer=pydoc.plaintext)
    for name in paw4d.__all__:
        item = getattr(paw4d, name)
        if callable(item) and not (isinstance(item, type) and issubclass(item, BaseException)):
            doc = pydoc.render_doc(item, renderer=pydoc.plaintext)
            assert any(w in doc for w in words), f"{name}: no unit in its help"
    assert "chamfer [m]" in text and "psnr [dB]" in text and "pa_mpjpe [mm]" in text
