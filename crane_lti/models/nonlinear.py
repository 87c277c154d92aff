"""Reduced-coordinate nonlinear model of the floating telescopic crane.

The equations of motion are assembled from the kinematics (:mod:`crane_lti.models.geometry`),
the energies of sections 1.3-1.4 and the virtual work of section 1.5 of the report:

.. math::

    M(q) \\ddot q + H(q, \\dot q) = S(q) u,
    \\qquad M = \\sum_i m_i J_i^T J_i + \\sum_b J_b\\, e_b e_b^T,

    H = \\underbrace{\\sum_i m_i J_i^T \\dot J_i \\dot q}_{\\text{inertial}}
      + \\underbrace{\\partial V_g / \\partial q}_{\\text{gravity}}
      + \\underbrace{\\partial V_k / \\partial q}_{\\text{springs}}
      - \\underbrace{Q_{diss}}_{\\text{dampers}},

with ``q = (y1, th1, th2, s)`` and ``u = (Fw1, Fw2, M, F)``. ``CraneModel(lock_s=s0)``
is the same model with the telescope locked at ``s0``: the Problem 2 model in
``(y1, th1, th2)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import control
import numpy as np

from crane_lti.checks import as_array, as_float, check_names
from crane_lti.models.geometry import COORDS, INPUTS, POINTS, Kinematics
from crane_lti.params import CraneParams

__all__ = ["CraneModel", "SecondOrderSystem", "FORCE_TERMS"]

#: Names of the terms of H(q, qd), by physical origin (all on the left-hand side).
FORCE_TERMS: tuple[str, ...] = ("inertial", "gravity", "springs", "dampers")

_MASS_POINTS = ("CM1", "CM2", "CM3", "P")
_IDX = {
    "mass": [POINTS.index(n) for n in _MASS_POINTS],
    "H": [POINTS.index("H1"), POINTS.index("H2")],
    "CM2": POINTS.index("CM2"),
    "B": POINTS.index("B"),
}
_E_S = np.array([0.0, 0.0, 0.0, 1.0])  # virtual work of a force along s
_E_REL = np.array([0.0, -1.0, 1.0, 0.0])  # a torque between arm and boat, th2 - th1


class SecondOrderSystem:
    """Shared machinery of models ``M(q) qdd + H(q, qd) = S(q) u``.

    Subclasses define ``coords``, ``inputs``, ``n``, ``states``, :meth:`mass_matrix`,
    :meth:`forces` and :meth:`input_matrix`; this class adds the residual, the
    accelerations, the state derivative and the kinetic energy, all batched.
    """

    coords: tuple[str, ...]
    inputs: tuple[str, ...]
    states: tuple[str, ...]
    n: int

    def mass_matrix(self, q) -> np.ndarray:  # pragma: no cover - abstract
        """Mass matrix M(q), (..., n, n).

        Parameters
        ----------
        q : array_like, shape (..., n)
            Coordinates.
        """
        raise NotImplementedError

    def forces(self, q, qd) -> dict[str, np.ndarray]:  # pragma: no cover - abstract
        """Terms of H(q, qd) by origin, each (..., n).

        Parameters
        ----------
        q, qd : array_like, shape (..., n)
            Coordinates and rates.
        """
        raise NotImplementedError

    def input_matrix(self, q) -> np.ndarray:  # pragma: no cover - abstract
        """Input matrix S(q), (..., n, n_inputs).

        Parameters
        ----------
        q : array_like, shape (..., n)
            Coordinates.
        """
        raise NotImplementedError

    def _mhs(self, q, qd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M(q), H(q, qd) and S(q) together (subclasses may share work)."""
        return self.mass_matrix(q), self.H(q, qd), self.input_matrix(q)

    def _inputs(self, u, shape: tuple[int, ...]) -> np.ndarray:
        if u is None:
            return np.zeros(shape + (len(self.inputs),))
        return as_array(u, "u", len(self.inputs))

    def split_state(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Split a state (..., 2n) into coordinates and rates, checking it.

        Parameters
        ----------
        x : array_like, shape (..., 2n)
            States (q, qd).
        """
        x = as_array(x, "x", 2 * self.n)
        return x[..., : self.n], x[..., self.n :]

    def H(self, q, qd) -> np.ndarray:
        """Sum of all non-input terms of the equations of motion, (..., n).

        Parameters
        ----------
        q, qd : array_like, shape (..., n)
            Coordinates and rates.
        """
        return sum(self.forces(q, qd).values())

    def static_residual(self, q, u=None) -> np.ndarray:
        """Static residual ``dV/dq - S(q) u`` (zero at an equilibrium under inputs u).

        Parameters
        ----------
        q : array_like, shape (..., n)
            Coordinates.
        u : array_like, shape (..., 4), optional
            Constant inputs; zero if omitted.
        """
        _, H, S = self._mhs(q, np.zeros(np.shape(q)))
        u = self._inputs(u, np.shape(q)[:-1])
        return H - np.einsum("...aj,...j->...a", S, u)

    def static_force(self, q) -> np.ndarray:
        """Gravity plus spring terms ``dV/dq`` (the equilibrium residual at u = 0).

        Parameters
        ----------
        q : array_like, shape (..., n)
            Coordinates.
        """
        return self.H(q, np.zeros(np.shape(q)))

    def residual(self, q, qd, qdd, u=None) -> np.ndarray:
        """Equation residual ``M(q) qdd + H(q, qd) - S(q) u``, (..., n).

        Parameters
        ----------
        q, qd : array_like, shape (..., n)
            Coordinates and rates.
        qdd : array_like, shape (..., n)
            Accelerations.
        u : array_like, shape (..., 4), optional
            Inputs; zero if omitted.
        """
        qdd = as_array(qdd, "qdd", self.n)
        M, H, S = self._mhs(q, qd)
        u = self._inputs(u, np.shape(q)[:-1])
        return (
            np.einsum("...ab,...b->...a", M, qdd) + H - np.einsum("...aj,...j->...a", S, u)
        )

    def accelerations(self, q, qd, u=None) -> np.ndarray:
        """Accelerations ``qdd = M^-1 (S u - H)``, (..., n).

        Parameters
        ----------
        q, qd : array_like, shape (..., n)
            Coordinates and rates.
        u : array_like, shape (..., 4), optional
            Inputs (Fw1, Fw2, M, F); zero if omitted.

        Returns
        -------
        numpy.ndarray
        """
        M, H, S = self._mhs(q, qd)
        u = self._inputs(u, np.shape(q)[:-1])
        rhs = np.einsum("...aj,...j->...a", S, u) - H
        M, rhs = np.broadcast_arrays(M, rhs[..., None])
        return np.linalg.solve(M, rhs)[..., 0]

    def state_derivative(self, x, u=None) -> np.ndarray:
        """State derivative ``xdot = (qd, qdd)`` for x = (q, qd), (..., 2n).

        Parameters
        ----------
        x : array_like, shape (..., 2n)
            States.
        u : array_like, shape (..., 4), optional
            Inputs; zero if omitted.

        Returns
        -------
        numpy.ndarray
        """
        q, qd = self.split_state(x)
        qdd = self.accelerations(q, qd, u)
        qd = np.broadcast_to(qd, qdd.shape)
        return np.concatenate([qd, qdd], axis=-1)

    def kinetic_energy(self, q, qd) -> np.ndarray:
        """Kinetic energy ``T = qd^T M(q) qd / 2`` [J], shape (...).

        Parameters
        ----------
        q, qd : array_like, shape (..., n)
            Coordinates and rates.
        """
        qd = as_array(qd, "qd", self.n)
        return 0.5 * np.einsum("...a,...ab,...b->...", qd, self.mass_matrix(q), qd)

    def output_names(self) -> tuple[str, ...]:
        """Signals that :meth:`outputs` can return (here: the states)."""
        return self.states

    def outputs(self, x, names: Sequence[str] | str | None = None) -> np.ndarray:
        """Named state signals of states x (..., 2n) -> (..., n_out).

        Parameters
        ----------
        x : array_like, shape (..., 2n)
            States.
        names : str or sequence of str, optional
            Signals from :meth:`output_names` (default: the coordinates).
        """
        names = check_names(self.coords if names is None else names, self.output_names(), "output")
        x = as_array(x, "x", 2 * self.n)
        return np.stack([x[..., self.states.index(n)] for n in names], axis=-1)

    def to_iosys(self, outputs: Sequence[str] | None = None, name: str = "crane"):
        """A :class:`control.NonlinearIOSystem` of the model, with named signals.

        Parameters
        ----------
        outputs : sequence of str, optional
            Output signals (see :meth:`output_names`); default: the full state.
        name : str, optional
            System name.

        Returns
        -------
        control.NonlinearIOSystem
            States ``y1, th1, ..., y1_dot, ...``, inputs ``Fw1, Fw2, M, F``.

        Notes
        -----
        For ``control.find_eqpt``, ``control.linearize``, ``control.input_output_response``
        and ``control.interconnect``; a controller's ``to_iosys()``
        (``StateFeedback``, ``LQGController``) joins it by signal name
        (docs/guide.md, "The crane as a python-control system").
        """

        out_names = list(self.states if outputs is None else outputs)
        check_names(out_names, self.output_names(), "output")

        def updfcn(t, x, u, params):
            return self.state_derivative(x, u)

        def outfcn(t, x, u, params):
            return self.outputs(x, out_names)

        return control.nlsys(
            updfcn,
            outfcn,
            states=list(self.states),
            inputs=list(self.inputs),
            outputs=out_names,
            name=name,
        )


class CraneModel(SecondOrderSystem):
    """The crane in reduced coordinates, optionally with the telescope locked.

    Parameters
    ----------
    params : CraneParams, optional
        Parameters (default: :class:`CraneParams` defaults).
    lock_s : float, optional
        If given, the telescope extension is held at this value [m], >= 0 like
        ``CraneParams.s0`` (s < 0 would put the rod through the joint), and the model
        has the three coordinates ``(y1, th1, th2)`` (the Problem 2 model for
        ``lock_s = params.s0``).

    Attributes
    ----------
    coords : tuple of str
        Coordinate names, ``("y1", "th1", "th2", "s")`` or without ``"s"``.
    inputs : tuple of str
        ``("Fw1", "Fw2", "M", "F")``.
    states : tuple of str
        ``coords`` followed by their rates ``y1_dot, ...``.
    n : int
        Number of coordinates.
    kin : Kinematics
        The kinematic description used.

    Notes
    -----
    All methods accept batches: any leading axes on ``q``, ``qd``, ``x`` and ``u``
    broadcast against each other. ``u`` may be omitted (zero inputs). Complex arrays
    pass through unchanged, which the complex-step derivatives rely on.

    Examples
    --------
    >>> model = CraneModel(lock_s=20.0)
    >>> model.coords
    ('y1', 'th1', 'th2')
    >>> model.mass_matrix([0.0, 0.0, 0.0]).shape
    (3, 3)
    """

    def __init__(self, params: CraneParams | None = None, lock_s: float | None = None) -> None:
        if params is None:
            params = CraneParams()
        if not isinstance(params, CraneParams):
            raise TypeError(f"params must be a CraneParams, got {type(params).__name__}")
        if lock_s is not None:
            lock_s = as_float(lock_s, "lock_s", low=0.0)
        self.params = params
        self.lock_s = lock_s
        self.kin = Kinematics(params)
        self._free = np.arange(3 if lock_s is not None else 4)
        self.coords: tuple[str, ...] = tuple(COORDS[i] for i in self._free)
        self.inputs: tuple[str, ...] = INPUTS
        self.n = len(self.coords)
        self.states: tuple[str, ...] = self.coords + tuple(c + "_dot" for c in self.coords)
        m = params
        self._masses = np.array([m.m1, m.m2, m.m3, m.mL])
        # rotational inertia: J1 on th1, J2 + J3 on th2 (th3 = th2)
        self._inertia = np.diag([0.0, m.J1, m.J2 + m.J3, 0.0])

    def __repr__(self) -> str:
        lock = "" if self.lock_s is None else f", lock_s={self.lock_s}"
        return f"CraneModel(coords={self.coords}{lock})"

    def replace(self, **changes: float) -> CraneModel:
        """The same model (same locking) with some parameters changed.

        Parameters
        ----------
        **changes : float
            New parameter values by name (see :class:`CraneParams`).
        """
        return CraneModel(self.params.replace(**changes), lock_s=self.lock_s)

    # ------------------------------------------------------------------ helpers
    def _full(self, q, name: str = "q") -> np.ndarray:
        """Coordinates (..., n) -> full (..., 4), inserting the locked s."""
        q = as_array(q, name, self.n)
        if self.lock_s is None:
            return q
        s = np.full(q.shape[:-1] + (1,), self.lock_s, dtype=q.dtype)
        return np.concatenate([q, s], axis=-1)

    def _full_rate(self, qd, name: str = "qd") -> np.ndarray:
        qd = as_array(qd, name, self.n)
        if self.lock_s is None:
            return qd
        return np.concatenate([qd, np.zeros(qd.shape[:-1] + (1,), dtype=qd.dtype)], axis=-1)

    def _reduce_vec(self, v: np.ndarray) -> np.ndarray:
        return v[..., self._free]

    # ------------------------------------------------------------------ terms
    def _evaluate(self, qf: np.ndarray, qdf: np.ndarray | None, want_terms: bool = True):
        """One kinematic pass: full (4-coordinate) M, the H terms and S."""
        p = self.params
        ix = _IDX
        pos, J, bias = self.kin.evaluate(qf, qdf)  # all points
        Jm = J[..., ix["mass"], :, :]
        M = np.einsum("p,...pia,...pib->...ab", self._masses, Jm, Jm) + self._inertia
        jh = J[..., ix["H"], 1, :]  # vertical Jacobian rows of H1, H2 (..., 2, 4)
        S = np.zeros(qf.shape[:-1] + (4, 4), dtype=J.dtype)
        S[..., :, 0] = jh[..., 0, :]
        S[..., :, 1] = jh[..., 1, :]
        S[..., :, 2] = _E_REL
        S[..., :, 3] = _E_S
        if not want_terms:
            return M, None, S
        inertial = np.einsum("p,...pia,...pi->...a", self._masses, Jm, bias[..., ix["mass"], :])
        gravity = p.g * np.einsum("p,...pa->...a", self._masses, Jm[..., 1, :])
        yh = pos[..., ix["H"], 1]  # spring deflections from sea level
        ydh = np.einsum("...pa,...a->...p", jh, qdf)
        cable = pos[..., ix["CM2"], :] - pos[..., ix["B"], :]
        jcable = J[..., ix["CM2"], :, :] - J[..., ix["B"], :, :]
        springs = (
            p.kw * np.einsum("...p,...pa->...a", yh, jh)
            + p.k1 * np.einsum("...i,...ia->...a", cable, jcable)
            + p.k2 * (qf[..., 3] - p.l2 - p.l4)[..., None] * _E_S
        )
        dampers = (
            p.dw * np.einsum("...p,...pa->...a", ydh, jh)
            + p.dt * (qdf @ _E_REL)[..., None] * _E_REL
            + p.d * qdf[..., 3][..., None] * _E_S
        )
        terms = {"inertial": inertial, "gravity": gravity, "springs": springs, "dampers": dampers}
        return M, terms, S

    def _reduce_mat(self, M: np.ndarray) -> np.ndarray:
        return M[..., self._free[:, None], self._free[None, :]]

    def _mhs(self, q, qd):
        M, terms, S = self._evaluate(self._full(q), self._full_rate(qd))
        H = self._reduce_vec(sum(terms.values()))
        return self._reduce_mat(M), H, S[..., self._free, :]

    def mass_matrix(self, q) -> np.ndarray:
        """Mass matrix M(q), shape (..., n, n), symmetric positive definite.

        Parameters
        ----------
        q : array_like, shape (..., n)
            Coordinates.

        Returns
        -------
        numpy.ndarray
        """
        M, _, _ = self._evaluate(self._full(q), None, want_terms=False)
        return self._reduce_mat(M)

    def forces(self, q, qd) -> dict[str, np.ndarray]:
        """The terms of H(q, qd) by origin, each (..., n), on the left-hand side.

        Parameters
        ----------
        q, qd : array_like, shape (..., n)
            Coordinates and rates.

        Returns
        -------
        dict
            ``{"inertial", "gravity", "springs", "dampers"}``: Coriolis/centrifugal
            terms ``sum m J^T Jdot qd``, ``dV_grav/dq``, ``dV_springs/dq`` and
            ``-Q_diss``. Their sum is :meth:`H`.
        """
        _, terms, _ = self._evaluate(self._full(q), self._full_rate(qd))
        return {k: self._reduce_vec(v) for k, v in terms.items()}

    def input_matrix(self, q) -> np.ndarray:
        """Input matrix S(q), shape (..., n, 4), columns (Fw1, Fw2, M, F).

        Column j is the generalized force of a unit input j (virtual work).

        Parameters
        ----------
        q : array_like, shape (..., n)
            Coordinates.
        """
        _, _, S = self._evaluate(self._full(q), None, want_terms=False)
        return S[..., self._free, :]

    def potential_energy(self, q) -> np.ndarray:
        """Potential energy of gravity and all springs [J], shape (...).

        Parameters
        ----------
        q : array_like, shape (..., n)
            Coordinates.
        """
        p = self.params
        qf = self._full(q)
        pos = self.kin.positions(qf)
        y_mass = pos[..., _IDX["mass"], 1]
        yh = pos[..., _IDX["H"], 1]
        cable = pos[..., _IDX["CM2"], :] - pos[..., _IDX["B"], :]
        return (
            p.g * y_mass @ self._masses
            + 0.5 * p.kw * np.sum(yh**2, axis=-1)
            + 0.5 * p.k1 * np.sum(cable**2, axis=-1)
            + 0.5 * p.k2 * (qf[..., 3] - p.l2 - p.l4) ** 2
        )

    def energy(self, x) -> np.ndarray:
        """Total mechanical energy ``T + V`` of states x (..., 2n) [J].

        Parameters
        ----------
        x : array_like, shape (..., 2n)
            States.
        """
        q, qd = self.split_state(x)
        return self.kinetic_energy(q, qd) + self.potential_energy(q)

    def full_coordinates(self, q) -> np.ndarray:
        """Coordinates (..., n) completed to (y1, th1, th2, s) with the locked s.

        Parameters
        ----------
        q : array_like, shape (..., n)
            Coordinates.
        """
        return self._full(q)

    # ------------------------------------------------------------------ outputs
    def output_names(self) -> tuple[str, ...]:
        """Signals that :meth:`outputs` and :meth:`to_iosys` can return.

        The states, and ``x<point>``, ``y<point>`` for every point of
        :data:`crane_lti.models.geometry.POINTS` (e.g. ``xP``, ``yP``, ``yH1``).
        """
        pts = tuple(f"{c}{p}" for p in POINTS for c in ("x", "y"))
        return self.states + pts

    def outputs(self, x, names: Sequence[str] | str | None = None) -> np.ndarray:
        """Evaluate named output signals on states x (..., 2n) -> (..., n_out).

        Parameters
        ----------
        x : array_like, shape (..., 2n)
            States.
        names : str or sequence of str, optional
            Signals from :meth:`output_names` (default: the coordinates).

        Returns
        -------
        numpy.ndarray
        """
        names = check_names(self.coords if names is None else names, self.output_names(), "output")
        x = as_array(x, "x", 2 * self.n)
        q = self._full(x[..., : self.n])
        cols = []
        pts = None
        for name in names:
            if name in self.states:
                cols.append(x[..., self.states.index(name)])
            else:
                if pts is None:
                    pts = self.kin.positions(q)
                cols.append(pts[..., POINTS.index(name[1:]), "xy".index(name[0])])
        return np.stack(cols, axis=-1)
