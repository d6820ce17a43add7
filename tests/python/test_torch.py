"""paw4d.torch: frame and clip datasets with a DataLoader (skipped when torch is not importable)."""
import numpy as np
import pytest

torch = pytest.importorskip("torch")

import paw4d  # noqa: E402
import paw4d.torch as ptorch  # noqa: E402
import paw4d_fixture as fx  # noqa: E402


def test_frame_dataset_items_and_loader(dataset_dir):
    frames = ptorch.FrameDataset(dataset_dir, fields=("rgb", "mask", "depth", "joints"))
    assert len(frames) == 2 * fx.FRAMES
    item = frames[fx.FRAMES + 1]
    assert (item["sequence"], item["frame"]) == ("dogB_run_orbit", 1)
    assert item["rgb"].shape == (3, fx.HEIGHT, fx.WIDTH) and item["rgb"].dtype == torch.float32
    assert item["mask"].dtype == torch.bool and item["depth"].dtype == torch.float32
    seq = paw4d.Dataset(dataset_dir)["dogB_run_orbit"]
    np.testing.assert_array_equal((item["rgb"] * 255).round().byte().permute(1, 2, 0).numpy(), seq.rgb(1))
    np.testing.assert_array_equal(item["depth"].numpy(), seq.depth(1))
    batch = next(iter(torch.utils.data.DataLoader(frames, batch_size=4, shuffle=False)))
    assert batch["rgb"].shape == (4, 3, fx.HEIGHT, fx.WIDTH) and batch["joints"].shape == (4, 35, 3)
    assert batch["K"].shape == (4, 3, 3) and list(batch["frame"]) == [0, 1, 2, 3]


def test_clip_dataset_windows(dataset_dir):
    clips = ptorch.ClipDataset(dataset_dir, length=3, stride=2, split="eval", fields=("rgb", "mesh"))
    assert len(clips) == 2  # starts 0 and 2 of 6 frames
    clip = clips[1]
    assert clip["frame"] == 2 and clip["rgb"].shape == (3, 3, fx.HEIGHT, fx.WIDTH)
    assert clip["vertices"].shape[0] == 3 and clip["world_from_camera"].shape == (3, 4, 4)
    with pytest.raises(ValueError):
        ptorch.ClipDataset(dataset_dir, length=0)
    with pytest.raises(ValueError):
        ptorch.FrameDataset(dataset_dir, fields=("normals",))
