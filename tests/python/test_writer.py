"""PredictionWriter: what it writes passes `paw4d-eval check` (round trip), what it refuses."""
import json
import os

import numpy as np
import pytest

import paw4d
import paw4d_fixture as fx
from conftest import run_cli


def test_written_prediction_passes_paw4d_eval_check(prediction_dir, dataset_dir):
    result = run_cli("paw4d-eval", "check", "--pred", prediction_dir, "--gt", dataset_dir)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "valid paw4d.prediction directory" in result.stdout
    assert paw4d.check_prediction(prediction_dir, dataset_dir) == []
    manifest = json.load(open(os.path.join(prediction_dir, "manifest.json")))
    assert manifest["format"] == "paw4d.prediction" and manifest["method"] == "PyTest"
    assert manifest["sequences"] == sorted(name for name, *_ in fx.SEQUENCES)
    assert not os.path.exists(prediction_dir + ".partial")


def test_written_files_read_back_identically(prediction_dir):
    v, f = paw4d.read_mesh(os.path.join(prediction_dir, "foxA_walk_follow", "mesh", "000003.ply"))
    assert v.shape == fx.gt_mesh(3)[0].shape and np.array_equal(f, fx.gt_mesh(3)[1])
    render = paw4d.read_image(os.path.join(prediction_dir, "foxA_walk_follow", "render", "000003.png"))
    assert render.shape == (fx.HEIGHT, fx.WIDTH, 4) and render.dtype == np.uint8
    assert np.load(os.path.join(prediction_dir, "foxA_walk_follow", "joints.npy")).shape == (fx.FRAMES, 35, 3)


def test_close_refuses_an_incomplete_prediction_and_publishes_nothing(tmp_path, dataset_dir):
    path = tmp_path / "incomplete"
    writer = paw4d.PredictionWriter(path, method="X", mesh_frame="world", gt=dataset_dir)
    v, f = fx.gt_mesh(0)
    writer.add_mesh("foxA_walk_follow", 0, v, f)
    writer.add_mesh("foxA_walk_follow", 2, v, f)  # frame 1 missing
    with pytest.raises(paw4d.FormatError) as info:
        writer.close()
    assert "problem" in str(info.value)
    assert not path.exists()
    # The same problems paw4d-eval check reports on the partial directory.
    result = run_cli("paw4d-eval", "check", "--pred", str(path) + ".partial", "--gt", dataset_dir)
    assert result.returncode != 0
    for line in paw4d.check_prediction(str(path) + ".partial", dataset_dir):
        assert line in result.stdout


def test_exception_inside_with_block_discards(tmp_path):
    path = tmp_path / "p"
    with pytest.raises(RuntimeError):
        with paw4d.PredictionWriter(path, method="X", mesh_frame="world") as w:
            w.add_mesh("foxA_walk_follow", 0, *fx.gt_mesh(0))
            raise RuntimeError("model crashed")
    assert not path.exists() and not (tmp_path / "p.partial").exists()


def test_bad_arguments_raise(tmp_path):
    with pytest.raises(paw4d.InvalidValueError):
        paw4d.PredictionWriter(tmp_path / "a", method="X", mesh_frame="screen")
    with pytest.raises(paw4d.InvalidValueError):
        paw4d.PredictionWriter(tmp_path / "b", method="X", mesh_frame="world", joint_layout="custom")
    w = paw4d.PredictionWriter(tmp_path / "c", method="X", mesh_frame="world")
    v, f = fx.gt_mesh(0)
    with pytest.raises(paw4d.InvalidValueError):
        w.add_mesh("../evil", 0, v, f)
    with pytest.raises(paw4d.InvalidValueError):
        w.add_mesh("s", 0, v, f + len(v))
    with pytest.raises(paw4d.InvalidValueError):
        w.set_trajectory("s", np.full((6, 3), np.nan))
    with pytest.raises(paw4d.InvalidValueError):
        w.set_joints("s", np.zeros((6, 35, 3)))  # no joint_layout
    with pytest.raises(paw4d.InvalidValueError):
        w.set_cameras("s", np.eye(3)[None], np.diag([1.0, 1, -1, 1])[None], fx.WIDTH, fx.HEIGHT)  # reflection
    w.discard()
    (tmp_path / "exists").mkdir()
    with pytest.raises(paw4d.IoError):
        paw4d.PredictionWriter(tmp_path / "exists", method="X", mesh_frame="world")


def test_format_1_1_fields_round_trip(tmp_path, dataset_dir):
    import hashlib
    pred = fx.write_own_world_prediction(str(tmp_path / "own"), dataset_dir, places_in_world=True)
    manifest = json.load(open(os.path.join(pred, "manifest.json")))
    assert manifest["format_version"] == paw4d.format_versions["prediction"] == "1.1.0"
    assert (manifest["uses_gt_cameras"], manifest["uses_gt_masks"], manifest["uses_gt_depth"]) == (False, False, False)
    assert manifest["places_in_world"] is True
    digest = hashlib.sha256(open(os.path.join(dataset_dir, "manifest.json"), "rb").read()).hexdigest()
    assert manifest["dataset"] == {"path": os.path.abspath(dataset_dir), "manifest_sha256": digest}
    for name, *_ in fx.SEQUENCES:  # its own cameras, read back as written (the moved GT cameras)
        cameras = paw4d.read_cameras(os.path.join(pred, name, "cameras.json"))
        s, R, t = fx.OWN_WORLD
        K, w = fx.gt_camera(4)
        assert np.allclose(cameras["K"][4], K, atol=1e-12)
        assert np.allclose(cameras["world_from_camera"][4][:3, 3], s * R @ w[:3, 3] + t, atol=1e-9)
    result = run_cli("paw4d-eval", "check", "--pred", pred, "--gt", dataset_dir, "--split", "all")
    assert result.returncode == 0, result.stdout + result.stderr
    # The evaluator reads the flags back (results echo them) and finds the dataset without --gt.
    results = paw4d.evaluate(pred, split="all", samples=500)
    echoed = results["prediction"]
    assert (echoed["uses_gt_cameras"], echoed["uses_gt_masks"], echoed["uses_gt_depth"]) == (False, False, False)
    assert results["dataset"]["matches_prediction"] is True


def test_unstated_gt_use_and_places_in_world_are_absent(tmp_path, dataset_dir):
    path = tmp_path / "p"
    with paw4d.PredictionWriter(path, method="X", mesh_frame="world", uses_gt_cameras=True, gt=dataset_dir) as w:
        for name, *_ in fx.SEQUENCES:
            for t in range(fx.FRAMES):
                w.add_mesh(name, t, *fx.gt_mesh(t))
    manifest = json.load(open(path / "manifest.json"))
    # Not stated = absent, as paw4d-import writes it (the format reads absent and null alike).
    assert "uses_gt_masks" not in manifest and "uses_gt_depth" not in manifest
    assert "places_in_world" not in manifest
    assert paw4d.evaluate(path, split="all", samples=500)["prediction"]["uses_gt_masks"] is None


def test_own_world_without_cameras_is_refused_on_close_with_the_evaluators_error(tmp_path, dataset_dir):
    path = tmp_path / "own"
    writer = paw4d.PredictionWriter(path, method="X", mesh_frame="world", uses_gt_cameras=False, gt=dataset_dir)
    for name, *_ in fx.SEQUENCES:
        for t in range(fx.FRAMES):
            writer.add_mesh(name, t, *fx.gt_mesh(t))
    writer.set_cameras("dogB_run_orbit", *(np.array(x) for x in zip(*[fx.gt_camera(t) for t in range(fx.FRAMES)])),
                       fx.WIDTH, fx.HEIGHT)  # only one of the two sequences has its cameras
    with pytest.raises(paw4d.FormatError) as info:
        writer.close()
    assert not path.exists()
    partial = str(path) + ".partial"
    evaluator = run_cli("paw4d-eval", "--pred", partial, "--gt", dataset_dir, "--split", "all")
    assert evaluator.returncode == 1
    refusal = evaluator.stderr.strip().splitlines()[-1]
    assert "foxA_walk_follow/cameras.json" in refusal and "uses_gt_cameras false" in refusal
    assert refusal.split("error: ")[-1] in str(info.value)  # the same line
    assert "dogB_run_orbit/cameras.json" not in str(info.value)
    check = run_cli("paw4d-eval", "check", "--pred", partial, "--gt", dataset_dir, "--split", "all")
    assert check.returncode == 1 and refusal.split("error: ")[-1] in check.stdout
