"""Tests of ivrkit.coursework.pipeline: the student's stages in the loop, tick by tick."""

import numpy as np
import pytest

import ivrkit
from ivrkit import vision
from ivrkit.coursework.pipeline import joint_angle_observer, located_spheres
from ivrkit.recorder import record_motion


def test_the_observer_passes_each_estimate_to_the_next_tick():
    seen = []

    def locate(images, cameras):
        return {"blue": np.array([0, 0, 2.5]), "green": np.array([0, 0, 6.0]), "red": None}

    def angles(spheres, *, previous=None):
        seen.append(None if previous is None else previous.copy())
        return np.full(3, len(seen), float)

    with ivrkit.Sim(image_size=32) as sim:
        recording = record_motion(sim, 0.4, observe=joint_angle_observer(locate, angles),
                                  progress=False)
    assert seen[0] is None and [p[0] for p in seen[1:]] == [1.0, 2.0, 3.0], seen
    np.testing.assert_array_equal(recording.observed["joints"][:, 0], [1, 2, 3, 4])
    assert np.isnan(recording.observed["red"]).all() and np.isnan(recording.observed["yellow"]).all()
    spheres = located_spheres(recording)
    assert spheres[0]["red"] is None and spheres[0]["yellow"] is None
    np.testing.assert_array_equal(spheres[2]["green"], [0, 0, 6.0])


def test_a_bad_estimate_is_recorded_as_nothing_and_not_passed_on():
    given = []

    def angles(spheres, *, previous=None):
        given.append(previous)
        return [np.nan, 0.0, 0.0] if len(given) == 1 else "not angles"

    observe = joint_angle_observer(lambda images, cameras: {}, angles)
    first, second = observe(None, None), observe(None, None)
    assert np.isnan(first["joints"]).any() and second["joints"] is None
    assert given == [None, None], "a non-finite estimate must not become the next previous"


def test_stages_must_be_callable_and_recordings_must_hold_spheres():
    with pytest.raises(TypeError, match="joint_angles must be callable, got int"):
        joint_angle_observer(vision.locate_spheres, 3)
    with ivrkit.Sim(image_size=32) as sim:
        recording = record_motion(sim, 0.1, progress=False)
    with pytest.raises(ValueError, match=r"recording.observed must hold the sphere positions"):
        located_spheres(recording)
