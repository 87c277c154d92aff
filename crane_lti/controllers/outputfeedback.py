"""LQG: a state feedback on the estimate of an observer, as a dynamic controller.

The controller, in deviation variables around the operating point, is

.. math::

    \\dot{\\hat x} = (A - B_u K - L C + L D_u K) \\hat x + L y, \\qquad u = -K \\hat x,

a named :class:`control.StateSpace` from the measured outputs to the actuated inputs.
Closed with the plant (:func:`control.interconnect`, signals connected by name), its
eigenvalues are those of ``A - B_u K`` and of ``A - L C`` (separation principle).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import control
import numpy as np

from crane_lti.analysis.linearization import LinearModel
from crane_lti.checks import check_names
from crane_lti.controllers._plant import sort_eigs
from crane_lti.controllers.observers import DEFAULT_MEASUREMENTS, DISTURBANCES, Observer, kalman
from crane_lti.controllers.statefeedback import StateFeedback, lqr

__all__ = ["LQGController", "lqg", "output_feedback"]


@dataclass(frozen=True, repr=False, eq=False)
class LQGController:
    """An observer-based output-feedback controller.

    Attributes
    ----------
    regulator : StateFeedback
        The state feedback ``u = -K x_hat``.
    observer : Observer
        The observer producing ``x_hat`` from the measurements and ``u``.
    controller : control.StateSpace
        Inputs: the measured outputs; outputs: the actuated inputs; states
        ``<state>_hat``.
    """

    regulator: StateFeedback
    observer: Observer
    controller: object

    def __repr__(self) -> str:
        return (f"LQGController(measurements={self.observer.outputs}, "
                f"inputs={self.regulator.inputs})")

    @property
    def eigenvalues(self) -> np.ndarray:
        """Regulator and observer eigenvalues together (the closed loop's, sorted)."""
        return sort_eigs(np.concatenate([self.regulator.eigenvalues,
                                         self.observer.eigenvalues]))

    def to_iosys(self, name: str = "lqg"):
        """The controller in absolute signals as a :class:`control.NonlinearIOSystem`.

        ``d x_hat = A_c x_hat + L (y - y0)``, ``u = u0 - K x_hat``, with ``y0`` the
        measured outputs at the operating point (of the nonlinear model the plant was
        linearized from, e.g. ``yP``; :attr:`controller` is the same system in deviation
        variables). Inputs are named like the measurements and outputs like the actuated
        inputs, so :func:`control.interconnect` closes it by signal name with
        ``CraneModel.to_iosys()`` (docs/guide.md).

        Parameters
        ----------
        name : str, optional
            System name.

        Returns
        -------
        control.NonlinearIOSystem
            States ``<state>_hat`` (zero at the operating point), inputs the measured
            outputs, outputs the actuated inputs.
        """
        reg, meas = self.regulator, list(self.observer.outputs)
        p, ctrl = reg.plant, self.controller
        Ac, L, C = (np.asarray(m, dtype=float) for m in (ctrl.A, ctrl.B, ctrl.C))
        u0 = p.u0[p.input_columns(reg.inputs)].copy()
        if isinstance(p.source, LinearModel):
            y0 = np.asarray(p.source.model.outputs(p.x0, meas), dtype=float)
        else:  # a StateSpace plant: deviation variables already, x0 = u0 = 0
            y0 = p.C(meas) @ p.x0 + p.D(meas) @ p.u0

        def updfcn(t, x, u, params):
            return Ac @ x + L @ (np.asarray(u, dtype=float) - y0)

        def outfcn(t, x, u, params):
            return u0 + C @ x

        return control.nlsys(updfcn, outfcn, states=list(ctrl.state_labels), inputs=meas,
                             outputs=list(reg.inputs), name=name)

    def closed_loop(
        self,
        disturbances: Sequence[str] | str | None = None,
        outputs: Sequence[str] | str | None = None,
        name: str = "lqg_loop",
    ):
        """Plant and controller interconnected by signal name (:func:`control.interconnect`).

        Parameters
        ----------
        disturbances : str or sequence of str, optional
            Plant inputs left as closed-loop inputs (default: the non-actuated inputs,
            e.g. ``Fw1, Fw2``).
        outputs : str or sequence of str, optional
            Plant outputs (states, point coordinates) and/or actuated inputs to expose
            (default: the states, then the actuated inputs).
        name : str, optional
            System name.

        Returns
        -------
        control.StateSpace
            States: the plant's, then ``<state>_hat``.
        """

        reg, obs = self.regulator, self.observer
        p = reg.plant
        if disturbances is None:
            disturbances = [i for i in p.inputs if i not in reg.inputs]
        disturbances = check_names(disturbances, p.inputs, "disturbance input")
        overlap = set(disturbances) & set(reg.inputs)
        if overlap:
            raise ValueError(f"disturbances {sorted(overlap)} are driven by the controller")
        if outputs is None:
            outputs = list(p.states) + list(reg.inputs)
        outputs = check_names(outputs, tuple(p.output_names) + reg.inputs, "output")
        plant_out = list(dict.fromkeys(
            list(obs.outputs) + [o for o in outputs if o not in reg.inputs]))
        plant = p.ss(list(disturbances) + list(reg.inputs), plant_out, name="plant")
        states = list(p.states) + list(self.controller.state_labels)
        sys = control.interconnect(
            [plant, self.controller], inplist=list(disturbances), outlist=list(outputs),
            inputs=list(disturbances), outputs=list(outputs), states=states, name=name,
            check_unused=False,
        )
        return control.ss(sys.A, sys.B, sys.C, sys.D, states=states,
                          inputs=list(disturbances), outputs=list(outputs), name=name)


def output_feedback(regulator: StateFeedback, observer: Observer,
                    name: str = "lqg") -> LQGController:
    """Combine a state feedback and an observer of the same plant into a controller.

    Parameters
    ----------
    regulator : StateFeedback
        From :func:`lqr`, :func:`place_poles` or the LMI designs.
    observer : Observer
        From :func:`kalman` or :func:`luenberger`, on the same plant.
    name : str, optional
        Name of the controller StateSpace.

    Returns
    -------
    LQGController

    Raises
    ------
    ValueError
        If the two were designed for different plants (states or A differ).
    """

    if not isinstance(regulator, StateFeedback) or not isinstance(observer, Observer):
        raise TypeError("regulator must be a StateFeedback and observer an Observer")
    p = regulator.plant
    if (regulator.states != observer.states
            or not np.array_equal(p.A, observer.plant.A)
            or not np.array_equal(p.B, observer.plant.B)):
        raise ValueError("regulator and observer were designed for different plants")
    clash = set(observer.outputs) & set(regulator.inputs)
    if clash:
        raise ValueError(f"signal names used both as measurement and input: {sorted(clash)}")
    K, L, C = regulator.K, observer.L, observer.C
    ucols = p.input_columns(regulator.inputs)
    Du = observer.D[:, ucols]
    Ac = p.A - p.B[:, ucols] @ K - L @ C + L @ Du @ K
    hat = [s + "_hat" for s in p.states]
    ctrl = control.ss(Ac, L, -K, np.zeros((K.shape[0], L.shape[1])), states=hat,
                      inputs=list(observer.outputs), outputs=list(regulator.inputs), name=name)
    return LQGController(regulator=regulator, observer=observer, controller=ctrl)


def lqg(
    lin,
    outputs: Sequence[str] | str = DEFAULT_MEASUREMENTS,
    inputs: Sequence[str] | str | None = None,
    *,
    Q=None,
    R=None,
    Qn=None,
    Rn=None,
    disturbances: Sequence[str] | str = DISTURBANCES,
    max_states: Mapping[str, float] | None = None,
    max_inputs: Mapping[str, float] | None = None,
) -> LQGController:
    """LQG output feedback: :func:`lqr` on the state, :func:`kalman` for the estimate.

    Parameters
    ----------
    lin : LinearModel or control.StateSpace
        The linear plant.
    outputs : str or sequence of str, optional
        Measured outputs (default ``y1, th1, th2``).
    inputs : str or sequence of str, optional
        Actuated inputs (default as in :func:`lqr`).
    Q, R : array_like, optional
        Regulator weights (default Bryson's rule, see :func:`lqr`).
    Qn, Rn : array_like, optional
        Disturbance and measurement noise intensities (see :func:`kalman`).
    disturbances : str or sequence of str, optional
        Process-noise inputs of the filter (default ``Fw1, Fw2``).
    max_states, max_inputs : mapping, optional
        Maximum-deviation overrides (Bryson's rule and scaling).

    Returns
    -------
    LQGController
        ``.controller`` (measurements -> actuated inputs), ``.closed_loop()``.

    Examples
    --------
    >>> import crane_lti as cl
    >>> from crane_lti.controllers import lqg
    >>> model = cl.CraneModel(lock_s=20.0)
    >>> lin = cl.linearize(model, cl.solve_equilibrium(model, [-0.008, -0.058, -0.029]))
    >>> c = lqg(lin, outputs=("y1", "th1", "th2"))
    >>> c.controller.input_labels, c.controller.output_labels
    (['y1', 'th1', 'th2'], ['M'])
    """
    reg = lqr(lin, inputs, Q, R, max_states=max_states, max_inputs=max_inputs)
    obs = kalman(reg.plant, outputs, disturbances, Qn, Rn,
                 max_states=max_states)
    return output_feedback(reg, obs)
