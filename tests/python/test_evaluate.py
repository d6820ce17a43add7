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


# ---- Bit-for-bit equality over every metric family and every protocol-1.1 path -------------
# The predictions the demo scores (scripts/demo.sh): paw4d-recon's GT-camera world-frame rows
# (vertex colours, joints, trajectory), the "ORMA (simulated priors)" row in its own world with
# its own cameras scored with --world-align, imported camera-frame rows with ICP, and
# single-image imports without a world placement. Each is scored by the CLI and by
# paw4d.evaluate with the same options; results.json must equal the dict exactly.

@pytest.fixture(scope="module")
def protocol_predictions(tmp_path_factory, dataset_dir, prediction_dir):
    import paw4d_fixture as fx
    root = tmp_path_factory.mktemp("protocol")
    return {
        "gt_cameras": prediction_dir,
        "own_world": fx.write_own_world_prediction(str(root / "own_world"), dataset_dir),
        "own_world_static_camera": fx.write_own_world_prediction(str(root / "own_static"), dataset_dir,
                                                                 frames_moving=False),
        "camera_frame": fx.write_camera_prediction(str(root / "camera"), dataset_dir),
        "single_image": fx.write_single_image_prediction(str(root / "single"), dataset_dir),
    }


CASES = [
    ("gt_cameras", ("--split", "all", "--samples", "1500", "--voxel-size", "0.01"),
     {"split": "all", "samples": 1500, "voxel_size": 0.01}),
    ("own_world", ("--split", "all", "--world-align", "auto", "--samples", "1500"),
     {"split": "all", "world_align": "auto", "samples": 1500}),
    ("own_world", ("--split", "all", "--world-align", "cameras", "--samples", "800"),
     {"split": "all", "world_align": "cameras", "samples": 800}),
    ("own_world", ("--split", "all", "--world-align", "trajectory", "--samples", "800", "--traj-align", "se3"),
     {"split": "all", "world_align": "trajectory", "samples": 800, "traj_align": "se3"}),
    ("own_world", ("--split", "all", "--world-align", "first-frames", "--align-frames", "3", "--samples", "800"),
     {"split": "all", "world_align": "first-frames", "align_frames": 3, "samples": 800}),
    ("own_world", ("--split", "all", "--world-align", "none", "--samples", "800"),
     {"split": "all", "world_align": "none", "samples": 800}),
    ("own_world_static_camera", ("--split", "all", "--world-align", "auto", "--samples", "800"),
     {"split": "all", "world_align": "auto", "samples": 800}),
    ("camera_frame", ("--split", "all", "--samples", "800", "--align", "icp", "--seed", "3"),
     {"split": "all", "samples": 800, "align": "icp", "seed": 3}),
    ("single_image", ("--split", "all", "--samples", "800"), {"split": "all", "samples": 800}),
]


@pytest.mark.parametrize("name, args, kwargs", CASES, ids=[f"{c[0]}-{'-'.join(c[1][2:4])}" for c in CASES])
def test_every_protocol_path_equals_the_cli_bit_for_bit(tmp_path, protocol_predictions, dataset_dir, name, args,
                                                        kwargs):
    pred = protocol_predictions[name]
    expected = cli_results(tmp_path, pred, dataset_dir, *args)
    got = paw4d.evaluate(pred, dataset_dir, **kwargs)
    # Exact: same keys and values, every float equal (==, not approx), and the same JSON text.
    assert got == expected
    assert json.dumps(got, sort_keys=True) == json.dumps(expected, sort_keys=True)
    # And without --gt / gt: the dataset the writer recorded, the same numbers.
    no_gt = tmp_path / "no_gt.json"
    result = run_cli("paw4d-eval", "--pred", pred, "--out", str(no_gt), *args)
    assert result.returncode == 0, result.stderr
    assert paw4d.evaluate(pred, **kwargs) == json.loads(no_gt.read_text())


def _non_null_metrics(results):
    found = set()
    for sequence in results["sequences"]:
        for key, value in sequence["metrics"].items():
            if value is not None:
                found.add(key)
    return found


def test_the_cases_cover_every_metric_of_the_protocol(tmp_path, protocol_predictions, dataset_dir):
    """Every metric results.json defines is a number in at least one of the compared cases (so
    the equality above covers every metric family), and the own world is really aligned."""
    covered, defined = set(), set()
    for name, args, kwargs in CASES:
        results = paw4d.evaluate(protocol_predictions[name], dataset_dir, **kwargs)
        covered |= _non_null_metrics(results)
        defined |= set(results["sequences"][0]["metrics"])
    assert defined - covered == set(), f"never computed: {sorted(defined - covered)}"
    own = paw4d.evaluate(protocol_predictions["own_world"], dataset_dir, split="all", world_align="cameras",
                         samples=800)
    plain = paw4d.evaluate(protocol_predictions["gt_cameras"], dataset_dir, split="all", samples=800)
    assert own["summary"]["sequence_mean"]["iou3d"] > 0.7  # aligned back from scale 3 and a rotation
    assert plain["summary"]["sequence_mean"]["iou3d"] > 0.7
    single = paw4d.evaluate(protocol_predictions["single_image"], dataset_dir, split="all", samples=800)
    assert single["summary"]["sequence_mean"].get("traj_rmse") is None  # no world placement, no trajectory
