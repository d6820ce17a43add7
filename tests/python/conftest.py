"""Shared fixtures of the paw4d Python tests: a synthetic dataset and a PredictionWriter
prediction (paw4d_fixture.py), written once per test session."""
import os
import subprocess

import pytest

import paw4d_fixture


def binary(name: str) -> str:
    """A toolkit command of the build under test (ctest sets PAW4D_BINARY_DIR)."""
    build = os.environ.get("PAW4D_BINARY_DIR")
    if not build:
        pytest.skip("PAW4D_BINARY_DIR is not set (run through ctest)")
    return os.path.join(build, "bin", name)


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([binary(args[0]), *args[1:]], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="session")
def dataset_dir(tmp_path_factory) -> str:
    return paw4d_fixture.write_dataset(str(tmp_path_factory.mktemp("paw4d") / "dataset"))


@pytest.fixture(scope="session")
def prediction_dir(tmp_path_factory, dataset_dir) -> str:
    return paw4d_fixture.write_prediction(str(tmp_path_factory.mktemp("paw4d") / "pred"), dataset_dir)
