"""The joint-slider viewer moves the arm and re-renders both cameras."""

import numpy as np
import pytest

import ivrkit
from ivrkit.widgets import joint_viewer


def test_viewer_sliders_move_the_arm_and_rerender():
    with ivrkit.Sim(image_size=64) as sim:
        viewer = joint_viewer(sim)
        assert [s.description for s in viewer.sliders] == ["q1", "q2", "q3", "q4"]
        assert viewer.sliders[1].max == pytest.approx(np.pi / 2)
        before = [image.value for image in viewer.images]
        viewer.sliders[2].value = -1.2
        np.testing.assert_allclose(sim.truth().joints, [0, 0, -1.2, 0])
        after = [image.value for image in viewer.images]
        assert before[1] != after[1], "camera 2 sees joint 3 move, its image must change"
        assert bytes(after[0]).startswith(b"\x89PNG")
