"""Reduced and dependent formulations linearize to the same state matrix.

The dependent model's flow, restricted to the constraint manifold and read in reduced
coordinates, is differentiated by central differences and compared with the exact
(complex-step) linearization of the reduced model at the same equilibrium.
"""

import numpy as np
import pytest

import crane_lti as cl


def reduced_flow_of_dependent(dm, x_red, u):
    """d/dt of the reduced state along the dependent model's flow at x_red.

    y1, th1, th2 are dependent coordinates themselves; s = d . e with d = r3 - r2 and
    e = (cos th2, sin th2), so s'' = d'' . e + 2 w d' . e' + d . (w' e' - w^2 e).
    """
    x_dep = dm.from_reduced(x_red[:4], x_red[4:])
    q, qd = x_dep[:9], x_dep[9:]
    qdd = dm.state_derivative(x_dep, u, alpha=0.0, beta=0.0)[9:]
    th, w, wd = q[5], qd[5], qdd[5]
    e = np.array([np.cos(th), np.sin(th)])
    ep = np.array([-np.sin(th), np.cos(th)])
    d = q[6:8] - q[3:5]
    dd = qd[6:8] - qd[3:5]
    ddd = qdd[6:8] - qdd[3:5]
    sdd = ddd @ e + 2 * w * dd @ ep + d @ (wd * ep - w**2 * e)
    return np.concatenate([x_red[4:], [qdd[1], qdd[2], qdd[5], sdd]])


@pytest.mark.parametrize("u", [np.zeros(4), np.array([0.0, 0.0, 1e7, 2e6])])
def test_dependent_and_reduced_linearize_alike(u):
    model = cl.CraneModel()
    dm = cl.DependentModel()
    eq = cl.make_equilibrium(
        model, cl.solve_equilibrium(model, cl.seed_initial_state()[:4], u), u
    )
    lin = eq.linear
    x0 = lin.x0()
    # the dependent model is at rest there too
    np.testing.assert_allclose(reduced_flow_of_dependent(dm, x0, u), 0.0, atol=1e-7)
    A = np.empty((8, 8))
    for j in range(8):
        step = 1e-5
        e = np.zeros(8)
        e[j] = step
        A[:, j] = (
            reduced_flow_of_dependent(dm, x0 + e, u) - reduced_flow_of_dependent(dm, x0 - e, u)
        ) / (2 * step)
    np.testing.assert_allclose(A, lin.A, rtol=1e-8, atol=1e-9 * np.abs(lin.A).max())
    # and therefore the same eigenvalues
    ev_dep = np.sort_complex(np.linalg.eigvals(A))
    ev_red = np.sort_complex(eq.eigenvalues)
    np.testing.assert_allclose(ev_dep, ev_red, rtol=1e-8, atol=1e-10)
