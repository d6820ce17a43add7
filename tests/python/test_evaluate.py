"""paw4d.evaluate equals paw4d-eval's results.json exactly; options, threads and bad input."""
import json
import os

import pytest

import paw4d
from conftest import run_cli


def cli_results(tmp_path, pred, gt, *args):
    out = tmp_path / "results.json"
    result = run_cli("paw4d-eval", "--pred", pred, "--gt", gt, "--out", str(out), *args)
    assert result.returncode == 0, result.stderr
    return json.loads(out.read_text())


@pytest.mark.parametrize("args, kwargs", [
    ((), {}),
    (("--split", "all", "--samples", "2000", "--seed", "5", "--voxel-rel", "1/64"),
     {"split": "all", "samples": 2000, "seed": 5, "voxel_rel": 1 / 64}),
    (("--split", "all", "--align", "sim3", "--traj-align", "se3", "--samples", "1000", "--threads", "1"),
     {"split": "all", "align": "sim3", "traj_align": "se3", "samples": 1000, "threads": 1}),
])
def test_evaluate_equals_the_cli_to_the_last_digit(tmp_path, prediction_dir, dataset_dir, args, kwargs):
    expected = cli_results(tmp_path, prediction_dir, dataset_dir, *args)
    got = paw4d.evaluate(prediction_dir, dataset_dir, **kwargs)
    assert got == expected  # same keys, same floats bit for bit (json round trip is exact)
    mean = got["summary"]["sequence_mean"]
    assert 0 < mean["iou3d"] <= 1 and mean["chamfer"] > 0 and mean["pa_mpjpe"] is not None


def test_camera_frame_prediction_scored_with_icp_equals_the_cli(tmp_path, dataset_dir):
    import paw4d_fixture as fx
    pred = fx.write_camera_prediction(str(tmp_path / "camera_pred"), dataset_dir)
    expected = cli_results(tmp_path, pred, dataset_dir, "--samples", "1000")
    got = paw4d.evaluate(pred, dataset_dir, samples=1000)
    assert got == expected
    assert got["summary"]["sequence_mean"]["iou3d"] > 0.8  # ICP undoes the unknown scale


def test_per_frame_csv_equals_the_cli(tmp_path, prediction_dir, dataset_dir):
    cli_csv = tmp_path / "cli.csv"
    result = run_cli("paw4d-eval", "--pred", prediction_dir, "--gt", dataset_dir, "--per-frame", str(cli_csv),
                     "--samples", "500")
    assert result.returncode == 0, result.stderr
    py_csv = tmp_path / "py.csv"
    paw4d.evaluate(prediction_dir, dataset_dir, samples=500, per_frame_csv=py_csv)
    assert py_csv.read_text() == cli_csv.read_text()


def test_a_closed_writer_stands_for_its_directory(tmp_path, dataset_dir):
    import paw4d_fixture as fx
    # GT-world meshes: the writer says it used the GT cameras (protocol 1.1 refuses a world-frame
    # prediction without cameras.json that did not).
    writer = paw4d.PredictionWriter(tmp_path / "p", method="W", mesh_frame="world", uses_gt_cameras=True,
                                    gt=dataset_dir)
    for t in range(fx.FRAMES):
        writer.add_mesh("foxA_walk_follow", t, *fx.gt_mesh(t))
    writer.close()
    results = paw4d.evaluate(writer, dataset_dir, samples=500)
    assert results["summary"]["sequence_mean"]["iou3d"] == 1.0
    assert results["summary"]["sequence_mean"]["chamfer"] < 0.05  # sampling noise of 500 samples


def test_thread_count_does_not_change_results(prediction_dir, dataset_dir):
    one = paw4d.evaluate(prediction_dir, dataset_dir, samples=500, threads=1)
    two = paw4d.evaluate(prediction_dir, dataset_dir, samples=500, threads=2)
    assert one == two


@pytest.mark.parametrize("kwargs, error, fragment", [
    ({"split": "train"}, paw4d.UsageError, "--split train"),
    ({"align": "affine"}, paw4d.UsageError, "--align affine"),
    ({"samples": 5}, paw4d.UsageError, "--samples 5"),
    ({"voxel_rel": 0.0}, paw4d.UsageError, "--voxel-rel"),
    ({"threads": -1}, paw4d.UsageError, "--threads"),
    ({"sequences": ["nope"]}, paw4d.UsageError, "nope"),
])
def test_bad_options_raise_the_cli_message(prediction_dir, dataset_dir, kwargs, error, fragment):
    with pytest.raises(error) as info:
        paw4d.evaluate(prediction_dir, dataset_dir, **kwargs)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_bad_directories_raise_the_cli_message(tmp_path, prediction_dir, dataset_dir):
    with pytest.raises(paw4d.IoError) as info:
        paw4d.evaluate(tmp_path / "none", dataset_dir)
    cli = run_cli("paw4d-eval", "--pred", str(tmp_path / "none"), "--gt", dataset_dir)
    assert cli.returncode == 1 and str(info.value) in cli.stderr
    with pytest.raises(TypeError):
        paw4d.evaluate(prediction_dir, dataset_dir, sampels=10)


def test_help_of_evaluate_is_complete():
    doc = paw4d.evaluate.__doc__
    for option in ("split", "sequences", "align", "traj_align", "samples", "seed", "voxel_rel", "voxel_size",
                   "allow_missing", "threads", "per_frame_csv", "metres", "millimetres", "dB", "Raises"):
        assert option in doc, option
