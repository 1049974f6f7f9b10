"""Which parts of the arm and the target each camera sees: ray-casting against balls.

The arm is modelled as balls: its four spheres, and each link as a chain of balls of the
link's radius, one radius apart (:data:`LINK_BALLS`). A ball's visibility from a camera is the
fraction of 37 rays through its disc (its centre and three rings of twelve) that reach it
before any other ball. :mod:`ivrkit.world.invariants` uses it for notebook 05's
configurations and for the target on task 2.1's motion; vision itself never does.

Positions in metres, world frame.

>>> [len(fractions) for *_, fractions in LINK_BALLS]   # balls along links 1, 2 and 3
[9, 19, 31]
"""

import numpy as np

from ivrkit import geometry
from ivrkit.camera import default_cameras
from ivrkit.clearance import BOX_HALF_SIZE
from ivrkit.world.arm import sphere_positions

_CAMERAS = default_cameras(800)
#: The box as a ball: its half-diagonal in the cameras' (vertical) image planes, m.
BOX_RADIUS = float(np.hypot(BOX_HALF_SIZE[0], BOX_HALF_SIZE[2]))
_RADII = np.array([geometry.SPHERE_RADII[c] for c in geometry.SPHERE_COLOURS])

#: The links as chains of balls, one a radius apart: (start sphere, end sphere, radius, fractions).
LINK_BALLS = tuple(
    (start, end, radius, np.linspace(0, 1, int(np.ceil(length / radius)) + 1))
    for (start, end), radius, length in zip((("yellow", "blue"), ("blue", "green"),
                                             ("green", "red")),
                                            geometry.LINK_RADII, geometry.LINK_LENGTHS))
_BALL_RADII = np.concatenate([_RADII] + [np.full(len(f), r) for _, _, r, f in LINK_BALLS])


def _maybe_covered(q, targets):
    """``(n,)`` bool: where some ball of the arm, nearer a camera, overlaps the target's disc."""
    points = sphere_positions(q)
    balls = [points[c] for c in geometry.SPHERE_COLOURS]
    for start, end, _, fractions in LINK_BALLS:
        balls += [points[start] + s * (points[end] - points[start]) for s in fractions]
    balls = np.stack(balls, axis=1)                                   # (n, balls, 3)
    ball_radii = _BALL_RADII
    covered = np.zeros(len(q), dtype=bool)
    for camera in _CAMERAS:
        target = camera.to_camera(targets)
        arm = camera.to_camera(balls.reshape(-1, 3)).reshape(balls.shape)
        seen_at = (target[:, :2] / target[:, 2:])[:, None]
        apart = np.linalg.norm(arm[..., :2] / arm[..., 2:] - seen_at, axis=2)
        reach = 1.1 * (geometry.TARGET_RADIUS / target[:, 2:] + ball_radii / arm[..., 2])
        nearer = arm[..., 2] < target[:, 2:] + geometry.TARGET_RADIUS
        covered |= np.any((apart < reach) & nearer, axis=1)
    return covered


def _arm_balls(q, target):
    """The arm as balls (its spheres, and its links as chains of balls), then the target."""
    spheres = sphere_positions(q)
    centres = [spheres[c] for c in geometry.SPHERE_COLOURS]
    for start, end, _, fractions in LINK_BALLS:
        centres += [spheres[start] + s * (spheres[end] - spheres[start]) for s in fractions]
    centres.append(np.asarray(target, float))
    return np.array(centres), np.append(_BALL_RADII, geometry.TARGET_RADIUS)


def hidden_fraction(q):
    """The least a moving sphere (blue, green, red) shows of its disc in one camera, per pose.

    Only the arm's own balls hide it (the target is left out), so a small value means a sphere
    mostly behind another sphere or a link in that camera.

    Parameters
    ----------
    q : (n, 4) float, radians

    Returns
    -------
    (n,) float, 0..1
        Per configuration, the minimum over the three spheres and both cameras of the fraction
        of rays through its disc that reach it first.

    >>> round(float(hidden_fraction([[0.0, 0.0, 0.0, 0.0]])[0]), 2)   # upright: all shows, nearly
    0.97
    """
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    points = sphere_positions(q)
    balls = [points[c] for c in geometry.SPHERE_COLOURS]
    for start, end, _, fractions in LINK_BALLS:
        balls += [points[start] + s * (points[end] - points[start]) for s in fractions]
    balls = np.stack(balls, axis=1)                                   # (n, balls, 3)
    return np.min([_visible_fractions(camera.position, i, balls, _BALL_RADII)
                   for camera in _CAMERAS for i in (1, 2, 3)], axis=0)


def box_visible(q, target, box):
    """How much of the box's disc each camera sees past the arm and the target, the lesser.

    The box is a ball of its half-diagonal (:data:`BOX_RADIUS`); vision triangulates it from
    both cameras, so the lesser fraction says whether it can be found.

    Parameters
    ----------
    q : (4,) float, radians
    target, box : (3,) float, m
        The target's and the box's centres.

    Returns
    -------
    float, 0..1

    >>> box_visible([0.0, 0.0, 0.0, 0.0], [0.0, 3.0, 7.0], [3.0, 0.0, 5.0])
    1.0
    >>> box_visible([0.0, 0.0, 0.0, 0.0], [0.0, 3.0, 7.0], [-1.5, 0.0, 2.6])  # behind the shoulder
    0.0
    """
    centres, radii = _arm_balls(q, target)
    centres = np.vstack([centres, np.asarray(box, dtype=float).reshape(1, 3)])
    radii = np.append(radii, BOX_RADIUS)
    return min(_visible_fraction(camera.position, len(radii) - 1, centres, radii)
               for camera in _CAMERAS)


def _least_visible(q, target):
    centres, radii = _arm_balls(q, target)
    fractions = []
    for i in range(4):
        best = max(_visible_fraction(camera.position, i, centres, radii) for camera in _CAMERAS)
        fractions.append(best)
    return min(fractions)


def _visible_fraction(eye, index, centres, radii):
    """The fraction of the rays from ``eye`` through ball ``index``'s disc that reach it first."""
    return float(_visible_fractions(eye, index, np.asarray(centres, float)[None], radii)[0])


def _visible_fractions(eye, index, centres, radii):
    """``(n,)``: :func:`_visible_fraction` for ``n`` scenes of balls at once, ``centres`` (n, B, 3)."""
    eye = np.asarray(eye, dtype=float)
    centre, radius = centres[:, index], radii[index]
    forward = (centre - eye) / np.linalg.norm(centre - eye, axis=1, keepdims=True)
    side = np.cross(forward, [0.0, 0.0, 1.0])
    length = np.linalg.norm(side, axis=1, keepdims=True)
    side = np.where(length > 1e-9, side / np.maximum(length, 1e-12), [1.0, 0.0, 0.0])
    up = np.cross(side, forward)
    angles = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    rho = np.concatenate([[0.0], np.repeat([0.3, 0.6, 0.9], 12)]) * radius
    turn = np.concatenate([[0.0], np.tile(angles, 3)])
    offsets = (rho[None, :, None] * (np.cos(turn)[None, :, None] * side[:, None]
                                     + np.sin(turn)[None, :, None] * up[:, None]))
    rays = centre[:, None] + offsets - eye                            # (n, rays, 3)
    rays /= np.linalg.norm(rays, axis=2, keepdims=True)
    relative = centres - eye                                          # (n, balls, 3)
    along = np.einsum("nrk,nbk->nrb", rays, relative)
    inside = along ** 2 - np.sum(relative ** 2, axis=2)[:, None] + radii ** 2
    with np.errstate(invalid="ignore"):
        hit = np.where(inside >= 0, along - np.sqrt(np.maximum(inside, 0)), np.inf)
    own = hit[..., index]
    others = np.delete(hit, index, axis=2)
    others = np.where(others > 0, others, np.inf)
    return np.mean(np.all(others >= own[..., None] - 1e-6, axis=2) & np.isfinite(own), axis=1)
