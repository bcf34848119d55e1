"""Checks of user-given values shared by the CLI, the library and the sweep axes.

Every check raises :class:`hexkit.errors.ParameterError` naming the field (or the CLI option)
and saying what was received. Numbers are accepted as Python or numpy scalars (``np.float32``,
``np.int64``), never as strings or booleans, and must be finite. Where a large value would
overflow or allocate without bound, the check has an upper limit and the message states it:

- :data:`MAX_STEPS` control samples per run (duration x rate): the run log takes about 0.7 kB per
  sample, so 10^6 samples is ~0.7 GB;
- :data:`MAX_POSES` poses per workspace analysis (``hexkit condition``), ~0.4 kB each;
- the physical bounds in :data:`LIMITS` (rates, bandwidths, damping, mass scales), well beyond any
  motion system and well below where (2 pi f)^2 or 1 / (2 zeta w) overflows or underflows.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from .errors import ParameterError

__all__ = ["LIMITS", "MAX_POSES", "MAX_STEPS", "check_steps", "finite_array", "integer", "limited", "name", "number", "rotation", "vector"]

MAX_STEPS = 1_000_000
MAX_POSES = 2_000_000

# Upper bounds (inclusive) of physical parameters: key -> (bound, unit).
LIMITS = {
    "rate_hz": (1e5, "Hz"),
    "bandwidth_hz": (1e4, "Hz"),
    "damping": (100.0, ""),
    "mass_scale": (1e3, ""),
    "duration": (1e6, "s"),
    "filter_hz": (1e5, "Hz"),
    "length_m": (10.0, "m"),
    "gravity": (1e3, "m/s^2"),
}


def _fmt(x) -> str:
    return f"{x:g}" if isinstance(x, float) else repr(x)


def _is_number(value) -> bool:
    return (isinstance(value, numbers.Real) or isinstance(value, np.number)) and not isinstance(value, (bool, np.bool_))


def number(value, field: str, *, minimum: float | None = None, maximum: float | None = None,
           inclusive_min: bool = False, inclusive_max: bool = True, unit: str = "") -> float:
    """``value`` as a finite float within [minimum, maximum] (open at minimum unless
    ``inclusive_min``).

    Raises:
        ParameterError: not a real number (str, bool, None, complex), non-finite or out of range;
            the message names ``field`` and the range.
    """
    if not _is_number(value) or isinstance(value, (complex, np.complexfloating)):
        raise ParameterError(field, f"must be a number, got {value!r} ({type(value).__name__})")
    try:
        v = float(value)
    except (OverflowError, ValueError):  # a Python int beyond float range
        raise ParameterError(field, f"must be a finite number, got {value!r}") from None
    if not math.isfinite(v):
        raise ParameterError(field, f"must be a finite number, got {_fmt(v)}")
    u = f" {unit}" if unit else ""
    low_bad = minimum is not None and (v < minimum or (v == minimum and not inclusive_min))
    high_bad = maximum is not None and (v > maximum or (v == maximum and not inclusive_max))
    if low_bad or high_bad:
        parts = []
        if minimum is not None:
            parts.append(f"{'>=' if inclusive_min else '>'} {minimum:g}{u}")
        if maximum is not None:
            parts.append(f"{'<=' if inclusive_max else '<'} {maximum:g}{u}")
        raise ParameterError(field, f"must be {' and '.join(parts)}, got {_fmt(v)}{u}")
    return v


def limited(value, field: str, key: str, *, minimum: float = 0.0, inclusive_min: bool = False) -> float:
    """:func:`number` with the upper bound of :data:`LIMITS` ``[key]``."""
    bound, unit = LIMITS[key]
    return number(value, field, minimum=minimum, maximum=bound, inclusive_min=inclusive_min, unit=unit)


def integer(value, field: str, *, minimum: int | None = None, maximum: int | None = None) -> int:
    """``value`` as an int (Python or numpy integer, or an integral float) within the bounds."""
    if isinstance(value, (bool, np.bool_)) or not _is_number(value):
        raise ParameterError(field, f"must be an integer, got {value!r} ({type(value).__name__})")
    if isinstance(value, (numbers.Integral, np.integer)):
        v = int(value)
    else:
        f = float(value)
        if not (math.isfinite(f) and f == int(f)):
            raise ParameterError(field, f"must be an integer, got {value!r}")
        v = int(f)
    if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
        lo = "" if minimum is None else f">= {minimum}"
        hi = "" if maximum is None else f"<= {maximum:.3g}" if maximum > 1e6 else f"<= {maximum}"
        raise ParameterError(field, f"must be {' and '.join(p for p in (lo, hi) if p)}, got {v}")
    return v


def name(value, field: str) -> str:
    """A non-empty string (no surrounding blanks)."""
    if not isinstance(value, str):
        raise ParameterError(field, f"must be a string, got {value!r} ({type(value).__name__})")
    if not value.strip():
        raise ParameterError(field, "is empty")
    return value


def finite_array(value, field: str, shape: int | tuple | None = None, *, minimum: float | None = None,
                 inclusive_min: bool = True, broadcast: bool = False) -> np.ndarray:
    """``value`` as a finite float array (a new array, never a view of the input).

    Args:
        shape: Required shape: None (any), an int n for (n,), or a tuple whose entries are ints
            or None (any length on that axis), e.g. ``(None, 6)``.
        minimum: Lower bound of every element (``inclusive_min``: whether it may be equal).
        broadcast: Accept a scalar for a fixed ``shape`` (every element the same).

    Raises:
        ParameterError: not numbers, wrong shape, a NaN or inf, or below ``minimum``; the
            message names ``field`` and what was received.
    """
    want = (shape,) if isinstance(shape, int) else None if shape is None else tuple(shape)
    if isinstance(value, (str, bytes)) or value is None:
        raise ParameterError(field, f"must be an array of numbers{_shape_text(want)}, got {value!r}")
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(field, f"must be an array of numbers{_shape_text(want)}, got {type(value).__name__}") from None
    if broadcast and a.ndim == 0 and want is not None and None not in want:
        a = np.full(want, float(a))
    if want is not None and (a.ndim != len(want) or any(w is not None and n != w for n, w in zip(a.shape, want))):
        raise ParameterError(field, f"must have shape {_shape_name(want)}{' (or be a scalar)' if broadcast else ''}, "
                                    f"got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(field, f"must be finite, got {np.array2string(a, precision=4, threshold=12)}")
    if minimum is not None and (np.any(a < minimum) if inclusive_min else np.any(a <= minimum)):
        raise ParameterError(field, f"must be {'>=' if inclusive_min else '>'} {minimum:g} everywhere, got "
                                    f"{np.array2string(a, precision=4, threshold=12)}")
    return a


def _shape_name(shape: tuple) -> str:
    return "(" + ", ".join("N" if w is None else str(w) for w in shape) + ("," if len(shape) == 1 else "") + ")"


def _shape_text(shape: tuple | None) -> str:
    return "" if shape is None else f" of shape {_shape_name(shape)}"


def vector(value, field: str, size: int | tuple[int, ...]) -> np.ndarray:
    """A finite float array of the given shape (``size`` an int means shape (size,));
    :func:`finite_array` with a fixed shape."""
    return finite_array(value, field, size)


def rotation(value, field: str = "rotation", tol: float = 1e-6) -> np.ndarray:
    """A 3x3 rotation matrix: finite, orthonormal (|R^T R - I| <= ``tol``) and det = +1."""
    R = vector(value, field, (3, 3))
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > tol:
        raise ParameterError(field, f"is not orthonormal: max |R^T R - I| = {err:.3g} (tolerance {tol:g})")
    if np.linalg.det(R) < 0:
        raise ParameterError(field, "is a reflection (det = -1), not a rotation")
    return R


def check_steps(duration: float, rate_hz: float, field: str = "duration") -> int:
    """The number of control samples ``duration x rate_hz``, at most :data:`MAX_STEPS`."""
    n = duration * rate_hz
    if n > MAX_STEPS:
        raise ParameterError(field, f"{duration:g} s at {rate_hz:g} Hz is {n:.3g} control samples; the limit is "
                                    f"{MAX_STEPS:.0e} (about {0.7e-6 * MAX_STEPS:.1f} GB of log); shorten the run "
                                    "or lower the rate")
    return int(round(n))
