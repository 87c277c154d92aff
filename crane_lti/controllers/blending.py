"""How a scheduled controller blends its grid designs: matrices or outputs.

The engines behind :class:`~crane_lti.controllers.scheduled.ScheduledController`. Each
takes the grid's designs (flattened, same recipe) and, at every sample, the weights
``w`` (bilinear in the pose, summing to one) and the reference trim (``y_ref``,
``u_ref``, the state ``x_ref``), and returns the command deviation from ``u_ref``.

:class:`MatrixBlend` (``blend = "matrices"``)
    **One** estimator and gain whose matrices are the weighted sums of the designs'. It
    is well defined because the designs share one state basis: the same recipe gives
    the same augmented model (plant states ``y1, th1, th2, s`` and rates, the wave
    model's states, which do not depend on the pose, the command biases, the delay
    states) in the same order, so ``sum w_ij A_ij`` acts on the same state. The state
    is continuous across grid cells and the matrices are continuous in the pose: the
    transfer is bumpless. With exact-output designs (the recommended compensator) the
    exact load point and the dynamics correction are evaluated about the reference:
    ``du = -F x_hat - K_z (P(x_ref + x_hat) - P(x_ref) - C_z x_hat)`` with ``F``,
    ``K_z``, ``C_z`` blended, and ``d = sum w_ij (d_ij(x, u) - d_ij(x_ref, u_ref))``
    (each design's equivalent input relative to the reference: zero at the reference
    trim).
:class:`OutputBlend` (``blend = "outputs"``)
    Every design runs, fed the same measurement and applied command shifted into its
    own frame; their command deviations are blended. With a design delay each design's
    delay states are told the command that went out (``ExactOutputController.track``).
    Measured (docs/workspace.md): the designs away from the pose drift far (their
    estimators see a plant that is not theirs), which the matrix blend avoids.
"""

from __future__ import annotations

import numpy as np

from crane_lti.controllers.compensator import estimator_controller
from crane_lti.controllers.exact import ExactOutputController
from crane_lti.controllers.protocol import LinearController

__all__ = ["BLENDS", "MatrixBlend", "OutputBlend", "linear_parts"]

#: The blends of a scheduled controller.
BLENDS: tuple[str, ...] = ("matrices", "outputs")
_EST = ("A", "B", "C", "L", "Lu", "F", "Cz")


def linear_parts(design) -> dict[str, np.ndarray]:
    """A design's linear form split by what drives it.

    ``x+ = A x + By dy + Bu du_applied + Bd du_out``, ``u = C x + Dy dy + Du du_applied``
    (``Bd``: the delay states of an exact-output design with a design delay, driven by
    the command that goes out when it is tracked; zero otherwise).

    Parameters
    ----------
    design : LinearController or ExactOutputController
        A grid design.

    Returns
    -------
    dict
    """
    if not isinstance(design, LinearController | ExactOutputController):
        raise TypeError("a grid design must be a LinearController or an "
                        f"ExactOutputController, got {type(design).__name__}")
    lc = design if isinstance(design, LinearController) else design.linear_controller()
    out = {"A": lc.A, "By": lc.By, "Bu": lc.Bu, "C": lc.C, "Dy": lc.Dy, "Du": lc.Du,
           "Bd": np.zeros(lc.Bu.shape)}
    if isinstance(design, ExactOutputController) and design.delay > 0:
        m = design.matrices  # the formulas of estimator_controller with delay, untied
        n = m["A"].shape[0]
        I_LC, I_LuC = np.eye(n) - m["L"] @ m["C"], np.eye(n) - m["Lu"] @ m["C"]
        out.update(A=m["A"] @ I_LC, By=m["A"] @ m["L"], C=-m["F"] @ I_LuC,
                   Dy=-m["F"] @ m["Lu"], Bd=m["B"])
    return out


def _block_diag(blocks) -> np.ndarray:
    n = sum(b.shape[0] for b in blocks)
    A, i = np.zeros((n, n)), 0
    for b in blocks:
        A[i:i + b.shape[0], i:i + b.shape[0]] = b
        i += b.shape[0]
    return A


class OutputBlend:
    """Every design run in parallel, their command deviations blended (module docstring).

    Parameters
    ----------
    designs : list
        The grid's designs, flattened.
    """

    def __init__(self, designs: list) -> None:
        self.designs = designs
        self.ops = [(np.asarray(d.y_op, dtype=float), np.asarray(d.u_op, dtype=float))
                    for d in designs]
        self.deviations = np.zeros((len(designs), len(designs[0].commands)))

    def reset(self, context) -> None:
        """Reset every design."""
        for d in self.designs:
            d.reset(context)
        self.deviations[:] = 0.0

    def step(self, k: int, y, u_applied, w: np.ndarray, y_ref, u_ref, x_ref) -> np.ndarray:
        """The blended command deviation of one sample (``x_ref`` unused)."""
        out = np.zeros(len(u_ref))
        for i, (wi, d, (y_op, u_op)) in enumerate(zip(w, self.designs, self.ops,
                                                      strict=True)):
            du = d.update(k, y - y_ref + y_op, u_applied - u_ref + u_op) - u_op
            self.deviations[i] = du
            out += wi * du
        for d, (_, u_op) in zip(self.designs, self.ops, strict=True):
            if isinstance(d, ExactOutputController):  # the command that goes out
                d.track(out + u_op)
        return out

    @property
    def state(self) -> np.ndarray:
        """The designs' states, stacked."""
        return np.concatenate([np.asarray(d.state, dtype=float) for d in self.designs])

    def state_names(self, prefixes) -> tuple[str, ...]:
        """``<prefix>_<state>`` of every design."""
        return tuple(f"{p}_{n}" for p, d in zip(prefixes, self.designs, strict=True)
                     for n in d.state_names)

    def linear(self, w: np.ndarray) -> dict[str, np.ndarray]:
        """Matrices of the linearization with frozen weights (states stacked)."""
        parts = [linear_parts(d) for d in self.designs]
        stack = {k: np.vstack([p[k] for p in parts]) for k in ("By", "Bu", "Bd")}
        Cw = np.hstack([wi * p["C"] for wi, p in zip(w, parts, strict=True)])
        Dw, Duw = (sum(wi * p[k] for wi, p in zip(w, parts, strict=True))
                   for k in ("Dy", "Du"))
        Bd = stack["Bd"]  # tracked delay states: driven by the blended command
        return {"A": _block_diag([p["A"] for p in parts]) + Bd @ Cw,
                "By": stack["By"] + Bd @ Dw, "Bu": stack["Bu"] + Bd @ Duw, "C": Cw,
                "Dy": Dw, "Du": Duw}


class MatrixBlend:
    """One estimator and gain, the designs' matrices blended (module docstring).

    Parameters
    ----------
    designs : list
        The grid's designs, flattened: all :class:`ExactOutputController` (one design
        delay) or all :class:`LinearController`.
    """

    def __init__(self, designs: list) -> None:
        self.designs = designs
        if all(isinstance(d, ExactOutputController) for d in designs):
            self.exact = True
            first = designs[0]
            if any(d.delay != first.delay or d.x_op.size != first.x_op.size
                   or (d.dynamics is None) != (first.dynamics is None) for d in designs):
                raise ValueError("every grid design must have the same design delay, "
                                 "plant states and dynamics correction (one recipe)")
            keys = _EST + (("Hw",) if first.dynamics is not None else ())
            self.stack = {k: np.stack([d.matrices[k] for d in designs]) for k in keys}
            self.stack["Kz"] = np.stack([d.output_gain for d in designs])
            self.delay, self.nm = first.delay, first.x_op.size
            if first.dynamics is not None:
                lin = first.dynamics.lin
                self.u_full = np.asarray(lin.u0, dtype=float).copy()
                self.wcols = [lin.inputs.index(c) for c in ("Fw1", "Fw2")]
                self.ucols = [lin.inputs.index(c) for c in first.commands]
        elif all(isinstance(d, LinearController) for d in designs):
            self.exact = False
            self.stack = {k: np.stack([getattr(d, k) for d in designs])
                          for k in ("A", "By", "Bu", "C", "Dy", "Du")}
        else:
            raise TypeError("a matrix blend needs grid designs that are all "
                            "ExactOutputController or all LinearController")
        self.reset(None)

    def reset(self, context) -> None:
        """Zero the state."""
        self._s = np.zeros(self.stack["A"].shape[1])
        self._prev = None

    def blend(self, w: np.ndarray) -> dict[str, np.ndarray]:
        """The weighted sums of the designs' matrices."""
        idx = np.flatnonzero(w)
        return {k: np.tensordot(w[idx], v[idx], axes=1) for k, v in self.stack.items()}

    def step(self, k: int, y, u_applied, w: np.ndarray, y_ref, u_ref, x_ref) -> np.ndarray:
        """The command deviation of one sample."""
        m = self.blend(w)
        dy, du_app = y - y_ref, u_applied - u_ref
        if not self.exact:
            du = m["C"] @ self._s + m["Dy"] @ dy + m["Du"] @ du_app
            self._s = m["A"] @ self._s + m["By"] @ dy + m["Bu"] @ du_app
            return du
        if self.delay == 0:
            if self._prev is not None:  # the applied command's linear equivalent
                du_app = du_app + self.correction(self._prev[0], du_app, *self._prev[1:])
            xp = self._s + m["B"] @ du_app
        else:
            xp = self._s
        innov = dy - m["C"] @ xp
        xh = xp + m["Lu"] @ innov
        du = self.command(m, xh, x_ref)
        self._s = m["A"] @ (xp + m["L"] @ innov) + (m["B"] @ du if self.delay else 0.0)
        where = xh if self.delay == 0 else self._prediction(m["A"])
        self._prev = (xh, m, w, x_ref, u_ref)
        return du - self.correction(where, du, m, w, x_ref, u_ref)

    def command(self, m: dict, xh: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
        """``-F x_hat - K_z (P(x_ref + x_hat) - P(x_ref) - C_z x_hat)``."""
        n, nm = m["Cz"].shape[1], self.nm
        out_map = self.designs[0].output_map
        z = np.asarray(out_map(x_ref + xh[:nm]), dtype=float) - np.asarray(out_map(x_ref))
        return -m["F"] @ xh - m["Kz"] @ (z - m["Cz"] @ xh[:n])

    def correction(self, xh, du, m: dict, w: np.ndarray, x_ref, u_ref) -> np.ndarray:
        """``sum w_ij (d_ij(x, u) - d_ij(x_ref, u_ref))`` on the commands (or zero)."""
        if "Hw" not in m:
            return np.zeros(len(du))
        u = self.u_full.copy()
        u[self.wcols] += m["Hw"] @ xh
        u[self.ucols] = u_ref + du
        u_r = self.u_full.copy()
        u_r[self.ucols] = u_ref
        x = x_ref + xh[:self.nm]
        d = np.zeros(len(du))
        for i in np.flatnonzero(w):
            dyn = self.designs[i].dynamics
            d += w[i] * dyn.command_part(dyn(x, u) - dyn(x_ref, u_r))
        return d

    def _prediction(self, A: np.ndarray) -> np.ndarray:
        x = self._s
        for _ in range(self.delay - 1):
            x = A @ x
        return x

    @property
    def state(self) -> np.ndarray:
        """The estimator state."""
        return self._s.copy()

    def state_names(self, prefixes) -> tuple[str, ...]:
        """The designs' state names (one basis)."""
        return tuple(self.designs[0].state_names)

    def linear(self, w: np.ndarray) -> dict[str, np.ndarray]:
        """Matrices of the linearization with frozen weights."""
        m = self.blend(w)
        if not self.exact:
            return m
        d = self.designs[0]
        lc = estimator_controller(m, m["F"], delay=self.delay, Ts=d.Ts, measured=d.measured,
                                  commands=d.commands, y_op=d.y_op, u_op=d.u_op,
                                  state_names=d.state_names, recipe={})
        return {k: getattr(lc, k) for k in ("A", "By", "Bu", "C", "Dy", "Du")}
