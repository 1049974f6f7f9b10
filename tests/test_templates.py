"""The template images: `python -m ivrkit templates` renders exactly the committed files."""

import argparse

import numpy as np
import pytest

from ivrkit import data, geometry, templates
from ivrkit.__main__ import main
from ivrkit.vision.matching import template_masks


def test_command_regenerates_the_committed_files(tmp_path, capsys):
    assert main(["templates", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out.split()
    assert len(printed) == len(data.TEMPLATE_FILES)
    for name, filename in data.TEMPLATE_FILES.items():
        committed = (data.template_directory() / filename).read_bytes()
        rendered = (tmp_path / filename).read_bytes()
        assert rendered == committed, (
            f"{filename}: expected the rendered file to equal the committed one byte for byte, "
            f"got {len(rendered)} bytes against {len(committed)}")


def test_templates_show_the_objects_centred():
    loaded = data.load_templates()
    assert sorted(loaded) == ["box", "sphere"]
    for name, image in loaded.items():
        assert image.dtype == np.uint8 and image.ndim == 3
        assert image.shape[0] % 2 == 1 and image.shape[1] % 2 == 1, f"{name}: odd size expected"
        assert np.all(image[0] == 255) and np.all(image[:, 0] == 255), f"{name}: white margin"
    masks = template_masks()
    for name, mask in masks.items():
        rows, columns = np.nonzero(mask)
        centre = np.array(mask.shape) // 2
        offset = np.abs([rows.mean() - centre[0], columns.mean() - centre[1]]).max()
        assert offset < 1.5, f"{name}: expected the orange centred within 1.5 px, got {offset:.2f}"
    # The sphere's disc is round, the box stands upright twice as tall as wide.
    sphere_rows, sphere_columns = np.nonzero(masks["sphere"])
    assert np.ptp(sphere_rows) == pytest.approx(np.ptp(sphere_columns), abs=1)
    box_rows, box_columns = np.nonzero(masks["box"])
    assert np.ptp(box_rows) > 1.4 * np.ptp(box_columns)
    expected = 2 * geometry.TARGET_RADIUS * 476.7 / 17.5
    assert np.ptp(sphere_columns) + 1 == pytest.approx(expected, abs=1.5)


def test_missing_template_says_how_to_make_it(tmp_path):
    with pytest.raises(FileNotFoundError, match="python -m ivrkit templates"):
        data.load_templates(tmp_path)


def test_run_writes_into_the_given_directory(tmp_path):
    parser = argparse.ArgumentParser()
    templates.add_arguments(parser)
    assert templates.run(parser.parse_args(["--out", str(tmp_path / "t")])) == 0
    assert sorted(p.name for p in (tmp_path / "t").iterdir()) == ["box.png", "sphere.png"]
