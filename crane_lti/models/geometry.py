"""The one kinematic description of the crane.

Every point of the crane is a body-fixed offset on one of three planar bodies:

============  ======  =====================  ===========================================
point         body    offset in body frame   meaning
============  ======  =====================  ===========================================
``CM1``       1       (0, 0)                 centre of mass of the vessel
``H1``        1       (-b, -h1)              buoyancy spring/damper and wave force Fw1
``H2``        1       (b, -h1)               buoyancy spring/damper and wave force Fw2
``A``         1       (0, h2)                revolute joint, boat side
``B``         1       (0, h2 + l1)           cable anchor on the boat
``CM2``       2       (0, 0)                 centre of mass of the arm
``A2``        2       (-l1, 0)               revolute joint, arm side (same point as A)
``CM3``       3       (0, 0)                 centre of mass of the rod
``P``         3       (l4, 0)                point load
============  ======  =====================  ===========================================

In the reduced coordinates ``q = (y1, th1, th2, s)`` the bodies are placed by

* body 1: CM1 = (0, y1), angle th1;
* body 2: angle th2, CM2 such that A2 coincides with A;
* body 3: angle th3 = th2, CM3 = CM2 + s e(th2), e(th) = (cos th, sin th).

Hence every point is ``p(q) = (0, y1) + R(th1) a + R(th2) (c + k s e_x)`` with constant
``a``, ``c`` and ``k`` in {0, 1}. Positions, Jacobians ``dp/dq`` and the convective
acceleration ``(dJ/dt) qdot`` follow in closed form and are evaluated on batches
(any leading axes) without Python loops. All functions accept complex arrays, so
complex-step differentiation through them is exact.

The dependent-coordinate model uses :func:`body_offsets` and :meth:`Kinematics.body_poses`,
the plots use :meth:`Kinematics.positions`: nobody else writes a point's formula.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from crane_lti.checks import as_array, check_names
from crane_lti.params import CraneParams

__all__ = [
    "COORDS",
    "INPUTS",
    "POINTS",
    "Kinematics",
    "body_offsets",
]

#: Reduced coordinates, in order.
COORDS: tuple[str, ...] = ("y1", "th1", "th2", "s")
#: Inputs, in order: wave forces at H1 and H2, motor torque, telescope force.
INPUTS: tuple[str, ...] = ("Fw1", "Fw2", "M", "F")
#: Named points of the crane.
POINTS: tuple[str, ...] = ("CM1", "H1", "H2", "A", "B", "CM2", "A2", "CM3", "P")


def body_offsets(params: CraneParams) -> dict[str, tuple[int, tuple[float, float]]]:
    """Body and body-frame offset (from that body's centre of mass) of every point.

    Parameters
    ----------
    params : CraneParams
        Crane parameters.

    Returns
    -------
    dict
        ``{name: (body, (x, y))}`` with body 1 (vessel), 2 (arm) or 3 (rod).
    """
    p = params
    return {
        "CM1": (1, (0.0, 0.0)),
        "H1": (1, (-p.b, -p.h1)),
        "H2": (1, (p.b, -p.h1)),
        "A": (1, (0.0, p.h2)),
        "B": (1, (0.0, p.h2 + p.l1)),
        "CM2": (2, (0.0, 0.0)),
        "A2": (2, (-p.l1, 0.0)),
        "CM3": (3, (0.0, 0.0)),
        "P": (3, (p.l4, 0.0)),
    }


def _rot(th: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate 2-vectors ``v`` (..., n, 2) by angles ``th`` (...,) -> (..., n, 2)."""
    c = np.cos(th)[..., None]
    s = np.sin(th)[..., None]
    x, y = v[..., 0], v[..., 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=-1)


def _perp(v: np.ndarray) -> np.ndarray:
    """Rotate 2-vectors by +90 degrees: (x, y) -> (-y, x)."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


class Kinematics:
    """Positions, velocities and Jacobians of the crane's points in (y1, th1, th2, s).

    Parameters
    ----------
    params : CraneParams
        Crane parameters.

    Notes
    -----
    ``q`` and ``qd`` have shape ``(..., 4)``; results carry the same leading axes.
    """

    def __init__(self, params: CraneParams) -> None:
        self.params = params
        offsets = body_offsets(params)
        a1_local = np.array(offsets["A"][1])
        a2_local = np.array(offsets["A2"][1])
        a, c, k = [], [], []
        for name in POINTS:
            body, local = offsets[name]
            local = np.array(local)
            if body == 1:
                a.append(local)
                c.append(np.zeros(2))
            else:
                a.append(a1_local)
                c.append(local - a2_local)
            k.append(1.0 if body == 3 else 0.0)
        self._index = {n: i for i, n in enumerate(POINTS)}
        self._a = np.array(a)
        self._c = np.array(c)
        self._k = np.array(k)

    @staticmethod
    def _q(q, name: str = "q") -> np.ndarray:
        return as_array(q, name, 4)

    def _select(self, names: Sequence[str] | str | None) -> tuple[list[str], np.ndarray]:
        if names is None:
            names = list(POINTS)
        names = check_names(names, POINTS, "point")
        return names, np.array([self._index[n] for n in names], dtype=int)

    def _arm_vectors(self, q: np.ndarray, idx: np.ndarray):
        """R1 a, R2 (c + k s e_x) for the selected points, each (..., n, 2)."""
        s = q[..., 3][..., None]
        c = self._c[idx] + np.stack(
            [self._k[idx] * s, np.zeros_like(self._k[idx] * s)], axis=-1
        )
        ra = _rot(q[..., 1], np.broadcast_to(self._a[idx], c.shape))
        rc = _rot(q[..., 2], c)
        return ra, rc

    @staticmethod
    def _pos(q, ra, rc) -> np.ndarray:
        base = np.stack([np.zeros_like(q[..., 0]), q[..., 0]], axis=-1)[..., None, :]
        return base + ra + rc

    def _jac(self, q, idx, ra, rc) -> np.ndarray:
        ex2 = _rot(q[..., 2], np.array([[1.0, 0.0]]))  # (..., 1, 2)
        d_y1 = np.broadcast_to(np.array([0.0, 1.0]), ra.shape)
        d_s = np.broadcast_to(self._k[idx][:, None] * ex2, ra.shape)
        return np.stack([d_y1, _perp(ra), _perp(rc), d_s], axis=-1)

    def _bias(self, q, qd, idx, ra, rc) -> np.ndarray:
        w1 = qd[..., 1][..., None, None]
        w2 = qd[..., 2][..., None, None]
        sd = qd[..., 3][..., None, None]
        ey2 = _rot(q[..., 2], np.array([[0.0, 1.0]]))  # (..., 1, 2)
        k = self._k[idx][:, None]
        return -ra * w1**2 - rc * w2**2 + 2.0 * k * sd * w2 * ey2

    def evaluate(
        self, q: np.ndarray, qd: np.ndarray | None = None, names: Sequence[str] | str | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Positions, Jacobians and (if ``qd`` is given) convective accelerations at once.

        Parameters
        ----------
        q : array_like, shape (..., 4)
            Reduced coordinates.
        qd : array_like, shape (..., 4), optional
            Their rates.
        names : str or sequence of str, optional
            Points (default: all of :data:`POINTS`).

        Returns
        -------
        positions : numpy.ndarray, shape (..., n_points, 2)
        jacobians : numpy.ndarray, shape (..., n_points, 2, 4)
        biases : numpy.ndarray, shape (..., n_points, 2), or None without ``qd``
        """
        q = self._q(q)
        _, idx = self._select(names)
        ra, rc = self._arm_vectors(q, idx)
        pos = self._pos(q, ra, rc)
        jac = self._jac(q, idx, ra, rc)
        bias = None if qd is None else self._bias(q, self._q(qd, "qd"), idx, ra, rc)
        return pos, jac, bias

    def positions(self, q: np.ndarray, names: Sequence[str] | str | None = None) -> np.ndarray:
        """Positions of points.

        Parameters
        ----------
        q : array_like, shape (..., 4)
            Reduced coordinates (y1, th1, th2, s).
        names : str or sequence of str, optional
            Points (default: all of :data:`POINTS`).

        Returns
        -------
        numpy.ndarray, shape (..., n_points, 2)
            (x, y) of each point.
        """
        q = self._q(q)
        _, idx = self._select(names)
        return self._pos(q, *self._arm_vectors(q, idx))

    def position(self, name: str, q: np.ndarray) -> np.ndarray:
        """Position (..., 2) of one point; see :meth:`positions`.

        Parameters
        ----------
        name : str
            Point name (see :data:`POINTS`).
        q : array_like, shape (..., 4)
            Reduced coordinates.
        """
        return self.positions(q, [name])[..., 0, :]

    def jacobians(self, q: np.ndarray, names: Sequence[str] | str | None = None) -> np.ndarray:
        """Jacobians ``dp/dq`` of points.

        Parameters
        ----------
        q : array_like, shape (..., 4)
            Reduced coordinates.
        names : str or sequence of str, optional
            Points (default: all).

        Returns
        -------
        numpy.ndarray, shape (..., n_points, 2, 4)
            ``J[..., i, :, j] = d p_i / d q_j``.
        """
        q = self._q(q)
        _, idx = self._select(names)
        ra, rc = self._arm_vectors(q, idx)
        return self._jac(q, idx, ra, rc)

    def velocities(
        self, q: np.ndarray, qd: np.ndarray, names: Sequence[str] | str | None = None
    ) -> np.ndarray:
        """Velocities ``J(q) qd`` of points, shape (..., n_points, 2).

        Parameters
        ----------
        q, qd : array_like, shape (..., 4)
            Coordinates and rates.
        names : str or sequence of str, optional
            Points (default: all).
        """
        J = self.jacobians(q, names)
        return np.einsum("...pij,...j->...pi", J, self._q(qd, "qd"))

    def biases(
        self, q: np.ndarray, qd: np.ndarray, names: Sequence[str] | str | None = None
    ) -> np.ndarray:
        """Convective accelerations ``(dJ/dt) qd`` of points.

        The acceleration of a point is ``J(q) qdd + biases(q, qd)``.

        Parameters
        ----------
        q, qd : array_like, shape (..., 4)
            Coordinates and their rates.
        names : str or sequence of str, optional
            Points (default: all).

        Returns
        -------
        numpy.ndarray, shape (..., n_points, 2)
        """
        q = self._q(q)
        _, idx = self._select(names)
        ra, rc = self._arm_vectors(q, idx)
        return self._bias(q, self._q(qd, "qd"), idx, ra, rc)

    def body_poses(self, q: np.ndarray) -> np.ndarray:
        """Poses (x, y, theta) of the three bodies' centres of mass.

        Parameters
        ----------
        q : array_like, shape (..., 4)
            Reduced coordinates.

        Returns
        -------
        numpy.ndarray, shape (..., 9)
            ``(x1, y1, th1, x2, y2, th2, x3, y3, th3)``, the dependent coordinates.
        """
        q = self._q(q)
        cm = self.positions(q, ["CM1", "CM2", "CM3"])
        th = np.stack([q[..., 1], q[..., 2], q[..., 2]], axis=-1)
        return np.concatenate([cm, th[..., None]], axis=-1).reshape(*q.shape[:-1], 9)
