"""Validation at the public boundary: coerce, check, and return the value.

Every message names the parameter, what was expected and what came, for example
``q must have shape (4,), got (3,)``. Inner loops pass ``check=False`` to the public
functions (or call their own module's private core) and skip these checks.
"""

import numbers

import numpy as np

from ivrkit import geometry


def check_array(name, value, shape, *, finite=True):
    """Return ``value`` as a float array of ``shape``; ``None`` in ``shape`` matches any length.

    >>> check_array("q", [0, 1, 2, 3], (4,))
    array([0., 1., 2., 3.])
    >>> check_array("q", [0, 1, 2], (4,))
    Traceback (most recent call last):
    ...
    ValueError: q must have shape (4,), got (3,)
    """
    if isinstance(value, (str, bytes)) or value is None:
        raise TypeError(f"{name} must be an array of numbers with shape {_shape_text(shape)}, "
                        f"got {type(value).__name__}")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of numbers with shape {_shape_text(shape)}, "
                        f"got {type(value).__name__}") from None
    if array.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, array.shape)):
        raise ValueError(f"{name} must have shape {_shape_text(shape)}, got {array.shape}")
    if finite and not np.all(np.isfinite(array)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        index = bad[0] if len(bad) == 1 else bad
        raise ValueError(f"{name} must be finite, got {name}[{index}]={array[bad]}")
    return array


def check_points(name, value, dim=3):
    """Return ``value`` as ``(n, dim)`` rows and whether a single ``(dim,)`` row was given.

    >>> check_points("points", [1, 2, 3])
    (array([[1., 2., 3.]]), True)
    >>> check_points("uv", [1, 2, 3], dim=2)
    Traceback (most recent call last):
    ...
    ValueError: uv must have shape (2,) or (n, 2), got (3,)
    """
    if isinstance(value, (str, bytes)) or value is None:
        check_array(name, value, (dim,))  # raises the TypeError for a non-array
    shape = np.shape(value)
    if shape == (dim,):
        return check_array(name, value, (dim,))[None, :], True
    if len(shape) == 2:
        return check_array(name, value, (None, dim)), False
    raise ValueError(f"{name} must have shape ({dim},) or (n, {dim}), got {shape}")


def check_number(name, value, *, low=None, high=None, low_open=False):
    """Return ``value`` as a finite float in ``[low, high]`` (``(low, high]`` with ``low_open``).

    >>> check_number("seconds", 0.5, low=0)
    0.5
    >>> check_number("seconds", -1, low=0)
    Traceback (most recent call last):
    ...
    ValueError: seconds must be >= 0, got -1
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    number = float(value)
    if not np.isfinite(number):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if low is not None and (number < low or (low_open and number == low)):
        raise ValueError(f"{name} must be {'>' if low_open else '>='} {low}, got {value!r}")
    if high is not None and number > high:
        raise ValueError(f"{name} must be <= {high}, got {value!r}")
    return number


def check_int(name, value, *, low=None, high=None):
    """Return ``value`` as an int in ``[low, high]``.

    >>> check_int("image_size", 800, low=16)
    800
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    if (low is not None and value < low) or (high is not None and value > high):
        span = f"in [{low}, {high}]" if low is not None and high is not None else (
            f">= {low}" if low is not None else f"<= {high}")
        raise ValueError(f"{name} must be {span}, got {value!r}")
    return int(value)


def check_times(name, t):
    """Return ``(times, scalar)``: ``t`` as a finite float array of shape () or (n,), and whether
    it was a scalar.

    >>> check_times("t", 2.5)
    (array(2.5), True)
    >>> check_times("t", [[0.0]])
    Traceback (most recent call last):
    ...
    ValueError: t must have shape (n,), got (1, 1)
    """
    t = np.asarray(t, dtype=float) if not isinstance(t, (str, bytes)) else t
    if getattr(t, "ndim", None) == 0:
        return check_array(name, t, ()), True
    return check_array(name, t, (None,)), False


def check_choice(name, value, options):
    """Return ``value`` if it is one of ``options``.

    >>> check_choice("lighting", "fixed", ("fixed", "varying"))
    'fixed'
    >>> check_choice("lighting", "dim", ("fixed", "varying"))
    Traceback (most recent call last):
    ...
    ValueError: lighting must be one of ('fixed', 'varying'), got 'dim'
    """
    if value not in options:
        raise ValueError(f"{name} must be one of {tuple(options)!r}, got {value!r}")
    return value


def check_image(name, value):
    """Return ``value`` if it is an ``(H, W, 3) uint8`` RGB image.

    >>> check_image("image", np.zeros((4, 5, 3), np.uint8)).shape
    (4, 5, 3)
    >>> check_image("image", np.zeros((4, 5, 3)))
    Traceback (most recent call last):
    ...
    TypeError: image must have dtype uint8, got float64
    """
    if not isinstance(value, np.ndarray):
        raise TypeError(f"{name} must be a numpy array of shape (H, W, 3), "
                        f"got {type(value).__name__}")
    if value.dtype != np.uint8:
        raise TypeError(f"{name} must have dtype uint8, got {value.dtype}")
    if value.ndim != 3 or value.shape[2] != 3 or value.shape[0] < 1 or value.shape[1] < 1:
        raise ValueError(f"{name} must have shape (H, W, 3), got {value.shape}")
    return value


def check_q(q, *, name="q", limits=True):
    """Return joint angles as a float array of the shape given, ``(4,)`` or ``(n, 4)``.

    The one validator of joint vectors in the kit: everything that takes ``q`` calls it.

    Parameters
    ----------
    q : (4,) or (n, 4) array_like, radians
    name : str
        The parameter's name, for error messages.
    limits : bool
        Whether to insist on :data:`ivrkit.geometry.JOINT_LIMITS`.

    Returns
    -------
    (4,) or (n, 4) float, radians
        A new array (angles a hair past a limit, from float rounding, are clipped onto it).

    Raises
    ------
    ValueError
        On a wrong shape, NaN or infinite angles, or (with ``limits``) angles outside the limits.

    >>> check_q([0, 0, 0, 0])
    array([0., 0., 0., 0.])
    >>> check_q([0, 2, 0, 0])
    Traceback (most recent call last):
    ...
    ValueError: q[1]=2.0 is outside joint 2's limits [-1.571, 1.571]
    """
    array = np.asarray(q, dtype=float) if not isinstance(q, (str, bytes)) else q
    q = check_array(name, q, (4,) if getattr(array, "ndim", None) == 1 else (None, 4))
    return _within_limits(name, q) if limits else q


def _within_limits(name, q):
    """``q`` (4,) or (n, 4) clipped onto the joint limits; a ValueError naming the first angle
    outside (checked for all at once: this runs in every control tick)."""
    low, high = geometry.JOINT_LIMITS[:, 0], geometry.JOINT_LIMITS[:, 1]
    # A hair of tolerance so that limits computed in float (pi/2) are accepted.
    outside = (q < low - 1e-9) | (q > high + 1e-9)
    if outside.any():
        where = tuple(int(i) for i in np.argwhere(outside)[0])
        joint = where[-1]
        raise ValueError(f"{name}{''.join(f'[{i}]' for i in where)}={float(q[where])!r} is "
                         f"outside joint {joint + 1}'s limits [{low[joint]:.4g}, "
                         f"{high[joint]:.4g}]")
    return np.minimum(np.maximum(q, low), high)


def _shape_text(shape):
    inner = ", ".join("n" if s is None else str(s) for s in shape)
    return f"({inner},)" if len(shape) == 1 else f"({inner})"
