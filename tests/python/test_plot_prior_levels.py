"""scripts/plot_prior_levels.py: the PNG of the headline metrics against the prior level and its
Markdown table, from fabricated paw4d-eval results; bad inputs give one error line."""
import json
import os
import struct
import subprocess
import sys

import pytest

pytest.importorskip("matplotlib")

SCRIPT = os.path.join(os.path.dirname(__file__), "..", "..", "scripts", "plot_prior_levels.py")


def results(path, **means):
    with open(path, "w") as f:
        json.dump({"format": "paw4d.results", "summary": {"sequence_mean": means}}, f)
    return str(path)


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    return struct.unpack(">II", head[16:24])


def run(*args):
    return subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True, timeout=300)


def test_plot_and_table(tmp_path):
    levels = {0: 0.70, 0.5: 0.66, 1: 0.61, 2: 0.52}
    items = [f"{lv}=" + results(tmp_path / f"r{lv}.json", iou=v, iou3d=v / 2, chamfer=0.1 - v / 10, traj_rmse=None,
                                pa_mpjpe=100 + 10 * lv)
             for lv, v in levels.items()]
    ref = results(tmp_path / "gt.json", iou=0.72, iou3d=0.5, chamfer=0.03, traj_rmse=0.01, pa_mpjpe=95.0)
    out = tmp_path / "levels.png"
    r = run("--out", str(out), "--reference", ref, "--title", "test data", *reversed(items))
    assert r.returncode == 0, r.stderr
    # Four metrics with values (traj_rmse is null at every level: no panel) -> one row of 4 panels
    # of 3.2 x 2.6 inches at 110 dpi.
    assert png_size(out) == (352 * 4, 286)
    lines = r.stdout.strip().splitlines()
    assert lines[0] == "| level | IoU | IoU3D | Chamfer (m) | PA-MPJPE (mm) |"
    assert lines[2] == "| GT | 0.72 | 0.5 | 0.03 | 95 |"
    # Rows sorted by level whatever the argument order.
    assert [row.split("|")[1].strip() for row in lines[3:]] == ["0", "0.5", "1", "2"]
    assert lines[4] == "| 0.5 | 0.66 | 0.33 | 0.034 | 105 |"


def test_bad_inputs(tmp_path):
    good = results(tmp_path / "a.json", iou=0.7)
    not_results = tmp_path / "b.json"
    not_results.write_text(json.dumps({"format": "paw4d.prediction"}))
    cases = [
        (["0=" + good], "need at least two levels"),
        (["0=" + good, "x=" + good], "level 'x' is not a number"),
        (["0=" + good, good], "is not LEVEL=RESULTS"),
        (["0=" + good, f"1={not_results}"], "not a paw4d.results file"),
        (["0=" + good, f"1={tmp_path / 'missing.json'}"], "missing.json"),
    ]
    for args, message in cases:
        out = tmp_path / "x.png"
        r = run("--out", str(out), *args)
        assert r.returncode != 0, args
        assert message in r.stderr, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert not out.exists()
