"""paw4d.Dataset: lazy reading, dtypes/shapes/units, agreement with the files' writers, bad input."""
import json
import os
import shutil

import numpy as np
import pytest

import paw4d
import paw4d_fixture as fx


def test_sequences_len_iteration_and_lookup(dataset_dir):
    ds = paw4d.Dataset(dataset_dir)
    assert len(ds) == 2 and ds.sequence_names == ["foxA_walk_follow", "dogB_run_orbit"]
    assert [s.name for s in ds] == ds.sequence_names
    assert ds["dogB_run_orbit"] is ds[1]
    assert [s.name for s in paw4d.Dataset(dataset_dir, split="eval")] == ["foxA_walk_follow"]
    seq = ds[0]
    assert (len(seq), seq.fps, seq.species, seq.camera_mode, seq.split) == (fx.FRAMES, fx.FPS, "fox", "follow", "eval")
    with pytest.raises(KeyError):
        ds["nope"]
    with pytest.raises(IndexError):
        seq.rgb(fx.FRAMES)


def test_frames_have_documented_dtypes_shapes_and_values(dataset_dir):
    seq = paw4d.Dataset(dataset_dir)["foxA_walk_follow"]
    t = 2
    rgb, mask, depth = seq.rgb(t), seq.mask(t), seq.depth(t)
    expected_rgb, expected_mask, expected_depth = fx.render(t, *fx.gt_mesh(t))
    assert rgb.dtype == np.uint8 and rgb.shape == (fx.HEIGHT, fx.WIDTH, 3)
    assert np.array_equal(rgb, expected_rgb)  # RGB order, as written
    assert mask.dtype == np.uint8 and set(np.unique(mask)) == {0, 255}
    assert np.array_equal(mask, expected_mask)
    assert depth.dtype == np.float32 and depth.shape == (fx.HEIGHT, fx.WIDTH)
    assert np.array_equal(depth, expected_depth)
    assert ((depth > 0) == (mask > 0)).all()
    v, f = seq.mesh(t)
    ev, ef = fx.gt_mesh(t)
    assert v.dtype == np.float64 and f.dtype == np.int32 and np.array_equal(f, ef)
    np.testing.assert_allclose(v, ev, atol=1e-6)  # PLY stores float32 metres
    cams = seq.cameras
    assert cams.K.shape == (fx.FRAMES, 3, 3) and cams.world_from_camera.shape == (fx.FRAMES, 4, 4)
    assert (cams.width, cams.height) == (fx.WIDTH, fx.HEIGHT)
    K, w = fx.gt_camera(t)
    np.testing.assert_allclose(cams.K[t], K, atol=1e-12)
    np.testing.assert_allclose(cams.world_from_camera[t], w, atol=1e-12)
    np.testing.assert_allclose(cams.camera_from_world[t] @ cams.world_from_camera[t], np.eye(4), atol=1e-12)
    assert seq.joints.shape == (fx.FRAMES, 35, 3) and seq.joints.dtype == np.float32
    assert seq.meta["width"] == fx.WIDTH
    frame = seq.frame(t, fields=("rgb", "depth", "mesh", "joints"))
    assert set(frame) == {"sequence", "frame", "rgb", "depth", "vertices", "faces", "joints", "K", "world_from_camera"}


def test_depth_projects_onto_the_gt_mesh(dataset_dir):
    # Depth is planar camera z (metres) with OpenCV cameras: unprojected pixels lie on the mesh.
    seq = paw4d.Dataset(dataset_dir)[0]
    depth = seq.depth(0)
    K, w = seq.cameras.K[0], seq.cameras.world_from_camera[0]
    v, f = seq.mesh(0)
    vv, uu = np.nonzero(depth > 0)
    z = depth[vv, uu].astype(np.float64)
    x_cam = np.stack([(uu - K[0, 2]) / K[0, 0] * z, (vv - K[1, 2]) / K[1, 1] * z, z], axis=1)
    x_world = x_cam @ w[:3, :3].T + w[:3, 3]
    centred = (x_world - [0.05 * 0, 0, 0.3]) / [1.8 * 0.25, 0.25, 0.25]
    assert np.abs(np.linalg.norm(centred, axis=1) - 1).max() < 0.05


def test_lazy_open_reads_only_the_manifest(tmp_path, dataset_dir):
    copy = tmp_path / "ds"
    shutil.copytree(dataset_dir, copy)
    shutil.rmtree(copy / "foxA_walk_follow" / "rgb")
    ds = paw4d.Dataset(copy)  # opening does not touch frame files
    assert ds[0].depth(0).shape == (fx.HEIGHT, fx.WIDTH)
    with pytest.raises(paw4d.IoError) as info:
        ds[0].rgb(0)
    assert "000000.png" in str(info.value)


def test_bad_dataset_directories_raise_one_line_errors(tmp_path, dataset_dir):
    with pytest.raises(paw4d.IoError) as info:
        paw4d.Dataset(tmp_path / "missing")
    assert "missing" in str(info.value) and "\n" not in str(info.value)
    copy = tmp_path / "ds"
    shutil.copytree(dataset_dir, copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    manifest["format_version"] = "2.0.0"
    (copy / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(paw4d.FormatError) as info:
        paw4d.Dataset(copy)
    assert "manifest.json" in str(info.value)
    manifest["format_version"] = "1.0.0"
    manifest["sequences"][0]["name"] = "../escape"
    (copy / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(paw4d.FormatError):
        paw4d.Dataset(copy)
    (copy / "manifest.json").write_text("{ not json")
    with pytest.raises(paw4d.Error):
        paw4d.Dataset(copy)


def test_meta_is_read_by_the_toolkits_meta_reader(tmp_path, dataset_dir):
    seq = paw4d.Dataset(dataset_dir)["foxA_walk_follow"]
    with open(os.path.join(seq.path, "meta.json"), encoding="utf-8") as f:
        assert seq.meta == json.load(f)  # the whole file, as written
    copy = tmp_path / "ds"
    shutil.copytree(dataset_dir, copy)
    meta_path = copy / "foxA_walk_follow" / "meta.json"
    meta = json.loads(meta_path.read_text())
    for edit, needle in [({"format_version": "2.0.0"}, "2.0.0"), ({"fps": "fast"}, "fps"), ({"width": 0}, "x")]:
        meta_path.write_text(json.dumps({**meta, **edit}))
        with pytest.raises(paw4d.FormatError) as info:
            paw4d.Dataset(copy)["foxA_walk_follow"].meta
        assert str(meta_path) in str(info.value) and needle in str(info.value) and "\n" not in str(info.value)


def test_format_versions_list_every_versioned_format():
    assert set(paw4d.format_versions) == {
        "cameras", "model", "dataset", "prediction", "priors", "results", "plan", "species_table", "animals",
        "animals_generator", "blender_job", "shape_report", "leaderboard", "joint_regressor", "protocol"}
    assert all(v.count(".") == 2 for v in paw4d.format_versions.values())


@pytest.mark.parametrize("channel", ["Z", "Y"])
def test_depth_reads_both_the_legacy_and_the_opencv_readable_channel(tmp_path, dataset_dir, channel):
    # Dataset format 1.0 depth files name their one channel "Z"; newer ones "Y" (readable by OpenCV).
    copy = tmp_path / "ds"
    shutil.copytree(dataset_dir, copy)
    depth = paw4d.Dataset(dataset_dir)[0].depth(1)
    paw4d.write_exr(copy / "foxA_walk_follow" / "depth" / "000001.exr", {channel: depth})
    assert list(paw4d.read_exr(copy / "foxA_walk_follow" / "depth" / "000001.exr")) == [channel]
    assert np.array_equal(paw4d.Dataset(copy)[0].depth(1), depth)
