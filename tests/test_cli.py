"""What the command line tells a user: its help, warnings as one line once, clean errors, and
closing lines that say what happened (how many of how many, where the outputs went)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from synthglass.cli import main
from synthglass.formats import native
from tests import examples


def test_help_describes_the_tool_for_a_user(capsys):
    with pytest.raises(SystemExit) as stopped:
        main(["--help"])
    assert stopped.value.code == 0
    out = capsys.readouterr().out
    assert "glass" in out and "render" in out and "dispatches" not in out


def test_warnings_print_as_one_line_once(monkeypatch, capsys):
    def warn_twice(args):
        for _ in range(2):
            with warnings.catch_warnings():  # a filter change resets the registry, as in a study
                pass
            warnings.warn("no backbone weights given: random encoder", stacklevel=1)
        return 0

    monkeypatch.setattr("synthglass.commands.families.run", warn_twice)
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        before = warnings.showwarning
        assert main(["families"]) == 0
        assert warnings.showwarning is before  # main leaves the process's hook as it found it
    assert capsys.readouterr().err == "warning: no backbone weights given: random encoder\n"


@pytest.mark.parametrize("content", [b"root:x:0:0:root:/root:/bin/bash\n", b"", bytes(range(256))])
def test_eval_of_a_file_that_is_no_checkpoint_is_one_clean_line(tmp_path, capsys, content):
    pytest.importorskip("torch")
    ckpt = tmp_path / "passwd"
    ckpt.write_bytes(content)
    assert main(["eval", "--ckpt", str(ckpt), "--data", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err == (f"synthglass eval: error: {ckpt}: not a readable synthglass checkpoint (give a best.pt or "
                   "last.pt written by synthglass train)\n")


def test_eval_counts_images_and_warns_when_they_are_few(monkeypatch, tmp_path, capsys):
    pytest.importorskip("torch")
    from synthglass.engine import evaluate

    def report(images):
        return {"split": "test", "overall": {"images": images, "segmentation": {"iou": 0.9559}}}

    for images, counted, warned in ((1, "1 image;", True), (9, "9 images;", True), (10, "10 images;", False)):
        monkeypatch.setattr(evaluate, "evaluate_checkpoint", lambda *args, n=images: report(n))
        assert main(["eval", "--ckpt", "x.pt", "--data", str(tmp_path)]) == 0
        captured = capsys.readouterr()
        assert counted in captured.out and "iou 0.9559" in captured.out
        assert ("warning: these metrics rest on" in captured.err) == warned
        assert len(captured.err.splitlines()) == int(warned)


def test_preview_says_when_it_shows_only_some_samples(tmp_path, capsys):
    run = tmp_path / "run"
    rng = np.random.default_rng(0)
    for index in range(3):
        folder = native.sample_folder(run, index)
        folder.mkdir(parents=True)
        native.write_sample(folder, **examples.example_sample(rng, width=40, height=32, index=index))
    assert main(["preview", str(run), "--count", "2", "--width", "40"]) == 0
    assert "showing 2 of 3 samples; --count N to change" in capsys.readouterr().out
    assert main(["preview", str(run), "--width", "40"]) == 0
    assert f"wrote {run / 'preview.png'} (3 samples)" in capsys.readouterr().out


def test_train_closing_line_says_where_the_checkpoints_went():
    pytest.importorskip("torch")
    from synthglass.commands.train import closing_line

    summary = {"out": "runs/smoke", "steps": 3, "epochs": 1, "seconds": 12.34, "best_value": 0.25,
               "best_epoch": 0}
    assert closing_line(summary, "val/loss") == ("trained 3 steps in 12.3 s; best runs/smoke/best.pt "
                                                 "(val/loss 0.2500 after epoch 1); last runs/smoke/last.pt")
    line = closing_line({**summary, "best_value": None, "best_epoch": None}, "val/loss")
    assert "no best.pt" in line and "runs/smoke/last.pt" in line
