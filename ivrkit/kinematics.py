"""Forward kinematics and the Jacobian of the arm, derived once with SymPy.

The arm is a chain of four revolute joints; :data:`CHAIN` describes it as data. Walking the
chain from the base composes one rotation per joint and one translation per link:

.. math::

    R = R_z(q_1)\\,R_x(q_2)\\,R_y(q_3), \\qquad
    \\mathrm{FK}(q) = \\begin{pmatrix}0\\\\0\\\\2.5\\end{pmatrix}
        + R\\begin{pmatrix}0\\\\0\\\\3.5\\end{pmatrix}
        + R\\,R_x(q_4)\\begin{pmatrix}0\\\\0\\\\3\\end{pmatrix}

SymPy derives the expressions once (:func:`symbolic_fk`, :func:`symbolic_jacobian`); they are
turned into numpy functions once (``lambdify``) and the numeric functions
(:func:`forward_kinematics`, :func:`jacobian`, :func:`joint_positions`) never touch SymPy again,
so control loops can call them at every tick. :func:`workspace_distance` (from
:mod:`ivrkit.workspace`) says how far a point lies outside the reachable workspace.

Conventions: world frame = robot base frame (origin at the yellow sphere's centre, z up), metres,
radians; joint vectors ``q`` are ``(4,)`` (or ``(n, 4)`` rows), points ``(3,)`` (or ``(n, 3)``).
The points of the arm are named after the spheres that mark them: ``yellow`` (joint 1, the
origin), ``blue`` (joints 2 and 3), ``green`` (joint 4) and ``red`` (the end effector).

>>> from ivrkit import kinematics
>>> kinematics.forward_kinematics([0, 0, 0, 0])
array([0., 0., 9.])
"""

import functools
from dataclasses import dataclass

import numpy as np
import sympy

from ivrkit import geometry
from ivrkit.checks import check_q

#: The joint variables q1..q4 (real SymPy symbols) used in every symbolic expression.
JOINT_SYMBOLS = sympy.symbols("q1:5", real=True)

#: Names of the points on the arm, from the base out (the spheres that mark them).
POINT_NAMES = geometry.SPHERE_COLOURS


@dataclass(frozen=True)
class Joint:
    """One revolute joint of the chain.

    Attributes
    ----------
    axis : {"x", "y", "z"}
        Rotation axis, in the frame of the joint before it.
    offset : (3,) float, m
        Translation from the previous joint to this one, in the previous joint's frame.
    limits : (2,) float, radians
        Lower and upper joint limit.
    point : str
        Name of the sphere centred on this joint (``""`` if it shares the previous one's).
    """

    axis: str
    offset: tuple
    limits: tuple
    point: str


def _build_chain():
    l1, l2, _ = geometry.LINK_LENGTHS
    names = "xyz"
    axes = [names[int(np.argmax(axis))] for axis in geometry.JOINT_AXES]
    offsets = [(0.0, 0.0, 0.0), (0.0, 0.0, l1), (0.0, 0.0, 0.0), (0.0, 0.0, l2)]
    points = ["yellow", "blue", "", "green"]
    return tuple(Joint(axis, offset, tuple(float(v) for v in limits), point)
                 for axis, offset, limits, point in zip(axes, offsets, geometry.JOINT_LIMITS, points))


#: The arm as data: joint 1 about z at the origin; joints 2 (x) and 3 (y) at the top of link 1;
#: joint 4 (x) at the end of link 2. Numbers come from :mod:`ivrkit.geometry`.
CHAIN = _build_chain()

#: The end effector's offset from joint 4 along link 3, in joint 4's frame, m.
END_EFFECTOR_OFFSET = (0.0, 0.0, float(geometry.LINK_LENGTHS[2]))


def rotation(axis, angle):
    """Return the SymPy matrix rotating by ``angle`` about the coordinate ``axis``.

    .. math::

        R_x(\\theta) = \\begin{pmatrix}1&0&0\\\\0&\\cos\\theta&-\\sin\\theta\\\\
        0&\\sin\\theta&\\cos\\theta\\end{pmatrix}

    and likewise for ``y`` and ``z`` (active rotations, right-hand rule).

    Parameters
    ----------
    axis : {"x", "y", "z"}
    angle : sympy expression or number, radians

    Returns
    -------
    sympy.Matrix (3, 3)

    Raises
    ------
    ValueError
        If ``axis`` is not one of ``"x"``, ``"y"``, ``"z"``.

    >>> rotation("z", sympy.pi / 2) * sympy.Matrix([1, 0, 0])
    Matrix([
    [0],
    [1],
    [0]])
    """
    if axis not in ("x", "y", "z"):
        raise ValueError(f"axis must be one of ('x', 'y', 'z'), got {axis!r}")
    c, s = sympy.cos(angle), sympy.sin(angle)
    if axis == "x":
        return sympy.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return sympy.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return sympy.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _exact(vector):
    # Rationals (7/2, not 3.5) so that SymPy's simplification is exact.
    return sympy.Matrix([sympy.nsimplify(v) for v in vector])


@functools.lru_cache(maxsize=None)
def _symbolic_points():
    position = sympy.zeros(3, 1)
    orientation = sympy.eye(3)
    points = {}
    for joint, q in zip(CHAIN, JOINT_SYMBOLS):
        position = position + orientation * _exact(joint.offset)
        orientation = orientation * rotation(joint.axis, q)
        if joint.point:
            points[joint.point] = position
    points["red"] = position + orientation * _exact(END_EFFECTOR_OFFSET)
    return {name: sympy.ImmutableMatrix(sympy.expand(p)) for name, p in points.items()}


def symbolic_joint_positions():
    """Return the symbolic position of every sphere centre on the arm.

    Returns
    -------
    dict
        ``{"yellow", "blue", "green", "red"}`` -> sympy Matrix (3, 1) in ``q1..q4``, metres.

    >>> symbolic_joint_positions()["blue"].T
    Matrix([[0, 0, 5/2]])
    """
    return {name: sympy.Matrix(p) for name, p in _symbolic_points().items()}


def symbolic_fk():
    """Return the end effector's position as a SymPy expression in ``q1..q4``.

    Derived by walking :data:`CHAIN` (see the module docstring for the formula); computed once
    and cached, so calling it again is cheap.

    Returns
    -------
    sympy.Matrix (3, 1), metres

    >>> fk = symbolic_fk()
    >>> fk.subs({q: 0 for q in JOINT_SYMBOLS}).T
    Matrix([[0, 0, 9]])
    """
    return sympy.Matrix(_symbolic_points()["red"])


@functools.lru_cache(maxsize=None)
def _symbolic_jacobians():
    q = sympy.Matrix(JOINT_SYMBOLS)
    return {name: sympy.ImmutableMatrix(sympy.Matrix(p).jacobian(q))
            for name, p in _symbolic_points().items()}


def symbolic_jacobian():
    """Return the Jacobian of :func:`symbolic_fk` with respect to ``q1..q4``.

    .. math::

        J(q) = \\frac{\\partial\\,\\mathrm{FK}(q)}{\\partial q}, \\qquad
        J_{ij} = \\frac{\\partial x_i}{\\partial q_j}

    Returns
    -------
    sympy.Matrix (3, 4), metres per radian

    >>> symbolic_jacobian()[2, 0]  # joint 1 turns about z: it cannot change the height
    0
    """
    return sympy.Matrix(_symbolic_jacobians()["red"])


def _lambdify_rows(matrix):
    """Turn a SymPy matrix into ``f(q)`` for ``q`` of shape ``(n, 4)`` -> ``(n, *matrix.shape)``."""
    entries = list(matrix)
    # Only the entries that depend on q are lambdified (with common subexpressions shared);
    # the constant ones (the zeros, 5/2) are filled in from a template, so one call costs one
    # pass over the expressions and two array copies: it runs inside every fit and control tick.
    varying = [i for i, entry in enumerate(entries) if entry.free_symbols]
    template = np.array([0.0 if i in varying else float(entry) for i, entry in enumerate(entries)])
    function = sympy.lambdify(JOINT_SYMBOLS, [entries[i] for i in varying], modules="numpy",
                              cse=True)
    shape = matrix.shape

    def evaluate(q):
        if len(q) == 1:  # one configuration, as in every control tick: scalars, ~10x faster
            row = template.copy()
            if varying:
                row[varying] = function(*q[0].tolist())
            return row.reshape((1,) + shape)
        rows = np.tile(template, (len(q), 1))
        if varying:
            rows[:, varying] = np.stack(function(*q.T), axis=-1)
        return rows.reshape((len(q),) + shape)

    return evaluate


@functools.lru_cache(maxsize=None)
def _numeric():
    """The numeric functions: end effector and its Jacobian, and all points and Jacobians."""
    points = _symbolic_points()
    jacobians = _symbolic_jacobians()
    # All points in one function (and all Jacobians in another) share their subexpressions.
    all_points = sympy.Matrix.vstack(*[points[name].T for name in POINT_NAMES])
    all_jacobians = sympy.Matrix.vstack(*[jacobians[name] for name in POINT_NAMES])
    return (_lambdify_rows(points["red"][:, 0]), _lambdify_rows(jacobians["red"]),
            _lambdify_rows(all_points), _lambdify_rows(all_jacobians))


def _fk(q):
    """FK for already-checked ``(n, 4)`` angles -> ``(n, 3)``; the inner-loop version."""
    return _numeric()[0](q).reshape(len(q), 3)


def _jacobian(q):
    """Jacobian for already-checked ``(n, 4)`` angles -> ``(n, 3, 4)``."""
    return _numeric()[1](q)


def _points(q):
    """All sphere centres for checked ``(n, 4)`` angles -> ``(n, 4, 3)``, base to end effector."""
    return _numeric()[2](q)


def _point_jacobians(q):
    """Jacobians of all sphere centres for checked ``(n, 4)`` angles -> ``(n, 4, 3, 4)``."""
    return _numeric()[3](q).reshape(len(q), len(POINT_NAMES), 3, 4)


def joint_jacobians(q, *, check=True):
    """Return the Jacobian of every sphere centre on the arm.

    .. math::

        J_p(q) = \\frac{\\partial p(q)}{\\partial q}, \\qquad p \\in
        \\{p_\\text{yellow}, p_\\text{blue}, p_\\text{green}, p_\\text{red}\\}

    (derived with SymPy like :func:`symbolic_jacobian`; ``red`` is :func:`jacobian`).

    Parameters
    ----------
    q : (4,) or (n, 4) float, radians
    check : bool
        Validate ``q`` (shape, finite, limits); see :func:`forward_kinematics`.

    Returns
    -------
    dict
        ``{"yellow", "blue", "green", "red"}`` -> (3, 4) or (n, 3, 4) float, m/rad.

    Raises
    ------
    ValueError
        If ``q`` has the wrong shape, is not finite, or leaves the joint limits.

    >>> joint_jacobians([0, 0, 0, 0])["green"] + 0.0  # joint 4 does not move joint 4
    array([[ 0. ,  0. ,  3.5,  0. ],
           [ 0. , -3.5,  0. ,  0. ],
           [ 0. ,  0. ,  0. ,  0. ]])
    """
    rows, single = _rows(q, check)
    jacobians = _point_jacobians(rows)
    return {name: jacobians[0, i] if single else jacobians[:, i]
            for i, name in enumerate(POINT_NAMES)}


def _rows(q, check):
    """``q`` as ``(n, 4)`` rows and whether one vector was given; validated if ``check``."""
    if check:
        q = check_q(q)
    q = np.asarray(q, dtype=float)
    return (q[None, :], True) if q.ndim == 1 else (q, False)


def forward_kinematics(q, *, check=True):
    """Return the end effector's position for joint angles ``q``.

    .. math::

        \\mathrm{FK}(q) = (0, 0, 2.5)^T + R_z(q_1) R_x(q_2) R_y(q_3)
        \\left[(0, 0, 3.5)^T + R_x(q_4)(0, 0, 3)^T\\right]

    Parameters
    ----------
    q : (4,) or (n, 4) float, radians
        Joint angles within :data:`ivrkit.geometry.JOINT_LIMITS`.
    check : bool
        Validate ``q`` (shape, finite, limits). Inner loops that pass a checked float array
        may skip it.

    Returns
    -------
    (3,) or (n, 3) float, m

    Raises
    ------
    ValueError
        If ``q`` has the wrong shape, is not finite, or leaves the joint limits.

    >>> forward_kinematics([0, np.pi / 2, 0, 0]).round(6)  # joint 2 tips the arm towards -y
    array([ 0. , -6.5,  2.5])
    """
    rows, single = _rows(q, check)
    x = _fk(rows)
    return x[0] if single else x


def jacobian(q, *, check=True):
    """Return the end effector's Jacobian ``dFK/dq`` at joint angles ``q``.

    .. math::

        J(q) = \\frac{\\partial\\,\\mathrm{FK}(q)}{\\partial q} \\in \\mathbb{R}^{3\\times 4},
        \\qquad \\dot x = J(q)\\,\\dot q

    Parameters
    ----------
    q : (4,) or (n, 4) float, radians
    check : bool
        Validate ``q`` (shape, finite, limits); see :func:`forward_kinematics`.

    Returns
    -------
    (3, 4) or (n, 3, 4) float, m/rad

    Raises
    ------
    ValueError
        If ``q`` has the wrong shape, is not finite, or leaves the joint limits.

    >>> jacobian([0, 0, 0, 0]) + 0.0  # at q = 0 joint 2 swings the tip to -y, joint 3 to +x
    array([[ 0. ,  0. ,  6.5,  0. ],
           [ 0. , -6.5,  0. , -3. ],
           [ 0. ,  0. ,  0. ,  0. ]])
    """
    rows, single = _rows(q, check)
    j = _jacobian(rows)
    return j[0] if single else j


def joint_positions(q, *, check=True):
    """Return the centre of every sphere on the arm for joint angles ``q``.

    Parameters
    ----------
    q : (4,) or (n, 4) float, radians
    check : bool
        Validate ``q`` (shape, finite, limits); see :func:`forward_kinematics`.

    Returns
    -------
    dict
        ``{"yellow", "blue", "green", "red"}`` -> (3,) or (n, 3) float, m; ``red`` is the end
        effector, the same as :func:`forward_kinematics`.

    Raises
    ------
    ValueError
        If ``q`` has the wrong shape, is not finite, or leaves the joint limits.

    >>> joint_positions([0, 0, 0, 0])["green"]
    array([0., 0., 6.])
    """
    rows, single = _rows(q, check)
    points = _points(rows)
    return {name: points[0, i] if single else points[:, i] for i, name in enumerate(POINT_NAMES)}
