"""ivrkit: a headless two-camera robot-arm world for a first course in vision and robotics.

The data flows through the modules in this order::

    geometry, data, camera, trajectories, world, render, sim (the world, its cameras, the
    simulation)
    -> kinematics, workspace, clearance (SymPy FK and Jacobian; where the arm can reach)
    -> vision/ (pixels -> 3-D positions, joint angles, the target)
    -> loop/, control/ (the closed loop with stages you plug in; the reference's, null space)
    -> plots/, widgets (display only)
    -> coursework/, grading/, bench/ (notebooks, the instructor's side, measurements)

Each stage imports only the stages before it (a test checks the layers). The reference answers
(kinematics, vision, control, law) and the instructors' tools (grading, bench) are in the
repository's install only: the student kit holds the rest, which sets the work.

Conventions, used everywhere in the kit:

- frames: the world frame is the robot base frame, origin at the yellow sphere's centre, z up;
- positions in metres, angles in radians, time in simulated seconds;
- images are ``(H, W, 3) uint8`` RGB arrays; pixels are ``uv`` with u to the right, v down and
  pixel centres at integer coordinates;
- point sets are ``(n, 3)`` arrays, one point a row.

Submodules are imported on first use, so ``import ivrkit`` stays light: it never imports
matplotlib, ipywidgets or Jupyter, and not even pybullet until ``ivrkit.Sim`` is first used (so
that ``python -m ivrkit doctor`` can say what is wrong when pybullet is missing).

>>> import ivrkit
>>> ivrkit.geometry.LINK_LENGTHS
(2.5, 3.5, 3.0)
"""

import importlib

from ivrkit.camera import Camera
from ivrkit.world import World

__all__ = ["Camera", "Sim", "SimConfig", "Truth", "World"]
__version__ = "0.1.0"

_SUBMODULES = {
    "checks", "geometry", "world", "data", "trajectories", "camera", "render", "sim", "recorder",
    "progress", "kinematics", "workspace", "clearance", "vision", "control", "plots", "widgets",
    "coursework", "grading", "bench", "templates",
}

#: Names of the package that live in a submodule importing pybullet, loaded on first access.
_SIM_NAMES = {"Sim", "SimConfig", "Truth"}


def __getattr__(name):
    # PEP 562: subpackages such as `ivrkit.plots` load on first access.
    if name in _SUBMODULES:
        return importlib.import_module(f"ivrkit.{name}")
    if name in _SIM_NAMES:
        return getattr(importlib.import_module("ivrkit.sim"), name)
    raise AttributeError(f"module 'ivrkit' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | _SUBMODULES | _SIM_NAMES)
