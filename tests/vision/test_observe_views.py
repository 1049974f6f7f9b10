"""observe's two views at once (a thread for the second image's share) give the same numbers."""

import numpy as np
import pytest

from ivrkit import Sim, trajectories
from ivrkit.vision import observe


def same(x, y):
    return x is y if x is None or y is None else np.array_equal(x, y, equal_nan=True)


@pytest.mark.parametrize("lighting", ["fixed", "varying"])
def test_the_views_at_once_see_what_they_see_in_turn(lighting):
    with Sim(400, lighting) as sim:
        previous = None
        for tick in range(8):
            sim.command(trajectories.sinusoidal_joints(sim.t))
            sim.step(0.7)
            images = sim.render()
            at_once = observe(images, sim.cameras, previous=previous, parallel=True)
            in_turn = observe(images, sim.cameras, previous=previous, parallel=False)
            for name in ("joints", "target", "box"):
                assert same(getattr(at_once, name), getattr(in_turn, name)), (tick, name)
            assert at_once.spheres.keys() == in_turn.spheres.keys()
            for colour in at_once.spheres:
                assert same(at_once.spheres[colour], in_turn.spheres[colour]), (tick, colour)
            for view_at_once, view_in_turn in zip(at_once.pixels, in_turn.pixels):
                assert view_at_once.keys() == view_in_turn.keys()
                for key in view_at_once:
                    assert same(view_at_once[key], view_in_turn[key]), (tick, key)
            previous = in_turn.joints


def test_parallel_must_be_a_mode():
    with Sim(64) as sim:
        images = sim.render()
    with pytest.raises(ValueError, match=r"parallel must be one of \('auto', True, False\), "
                                         r"got 'yes'"):
        observe(images, sim.cameras, parallel="yes")
