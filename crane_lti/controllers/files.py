"""Controller files: every controller kind of the toolbox as JSON.

Kinds: :class:`LinearController`, the exact-output variant
(:class:`~crane_lti.controllers.exact.ExactOutputController`) and
:class:`~crane_lti.controllers.mpc.MPC` (its :meth:`~crane_lti.controllers.mpc.MPC.to_dict`
inside the file). :func:`controller_to_dict` / :func:`controller_from_dict` are the
in-memory forms (plain dictionaries: how a design travels to Monte Carlo workers);
:func:`save_controller` / :func:`load_controller` write and read them.

The file holds the matrices (shape and row-major data; Python's ``repr`` of a float
round-trips exactly), the signal names, ``Ts``, the operating point, the state names,
the design recipe and a description of the plant it was designed for (states, inputs,
operating coordinates and inputs). :func:`load_controller` with ``plant=`` checks that
the plant has the controller's signals and the same operating point.

Reading is as strict as for scenario files (:mod:`~crane_lti.controllers.file_schema`):
size and nesting limits, UTF-8 JSON only, one schema per kind checked before any object
is built (required keys, no unknown ones, numbers that are numbers, finite, shapes that
agree), and every error a :class:`ControllerFileError` naming the file and the dotted
key. Two things load with a warning, recorded on the controller as ``load_warnings``
(a tuple of messages): a file without a plant description (saved without ``plant=``)
loaded for a plant (:class:`~crane_lti.errors.ControllerFileWarning`: its states and
operating coordinates cannot be compared), and a controller whose state matrix has a
spectral radius above 1 (:class:`~crane_lti.errors.UnstableControllerWarning`, from
:func:`load_controller`: an unstable controller can be legitimate).

An :class:`~crane_lti.controllers.exact.ExactOutputController` is written with
its estimator matrices and names (kind ``"ExactOutputController"``); loading it needs
``plant=`` (a :class:`LinearModel`), whose model's exact outputs (the kinematics) it
uses for the regulated signals, and, for a controller with ``exact_dynamics`` (matrix
``Hw``), whose model's accelerations it corrects
(:class:`~crane_lti.controllers.exact.DynamicsCorrection`).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from crane_lti.analysis.linearization import LinearModel
from crane_lti.controllers.exact import (
    DynamicsCorrection,
    ExactOutputController,
    exact_output_map,
    linear_output_map,
)
from crane_lti.controllers.file_schema import (
    FORMAT,
    KINDS,
    RADIUS_TOL,
    VERSION,
    ControllerFileError,
    check_document,
    check_mpc_table,
    read_json,
    state_matrix,
)
from crane_lti.controllers.mpc import MPC
from crane_lti.controllers.protocol import LinearController
from crane_lti.errors import ControllerFileWarning, UnstableControllerWarning
from crane_lti.outputs import atomic_write_json

__all__ = [
    "FORMAT",
    "KINDS",
    "ControllerFileError",
    "controller_from_dict",
    "controller_to_dict",
    "load_controller",
    "save_controller",
]

_MATRICES = ("A", "By", "Bu", "C", "Dy", "Du")


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return _jsonable(float(obj))  # through the finite check below
    if obj is None or isinstance(obj, bool | int | float | str):
        if isinstance(obj, float) and not np.isfinite(obj):
            raise ValueError(f"cannot write a non-finite number ({obj!r}) to a controller file")
        return obj
    raise TypeError(f"cannot write a {type(obj).__name__} to a controller file")


def _matrix(M: np.ndarray) -> dict:
    M = np.asarray(M, dtype=float)
    return {"shape": list(M.shape), "data": [float(v) for v in M.reshape(-1)]}


def _plant_description(plant) -> dict:
    if isinstance(plant, LinearModel):
        out = {"states": list(plant.states), "inputs": list(plant.inputs),
               "outputs": list(plant.model.output_names()),
               "q0": [float(v) for v in plant.q0], "u0": [float(v) for v in plant.u0]}
        params = getattr(plant.model, "params", None)
        if params is not None and hasattr(params, "as_dict"):
            out["params"] = {k: float(v) for k, v in params.as_dict().items()}
        return out
    raise TypeError(f"plant must be a LinearModel, got {type(plant).__name__}")


def controller_to_dict(ctrl, *, plant: LinearModel | None = None) -> dict:
    """A controller as a JSON-ready dictionary (what :func:`save_controller` writes).

    Parameters
    ----------
    ctrl : LinearController, ExactOutputController or MPC
        The controller.
    plant : LinearModel, optional
        The linearization it was designed for (its names and operating point are
        stored and checked on loading).

    Returns
    -------
    dict
    """

    head = {"format": FORMAT, "version": VERSION}
    described = None if plant is None else _plant_description(plant)
    if isinstance(ctrl, ExactOutputController):
        if ctrl.recipe.get("output_map") == "custom":
            raise ValueError("cannot write an ExactOutputController with a custom output_map "
                             "(a file rebuilds only the model's exact or the linear output)")
        doc = {
            **head, "kind": "ExactOutputController",
            "Ts": float(ctrl.Ts), "measured": list(ctrl.measured),
            "commands": list(ctrl.commands), "regulated": list(ctrl.regulated),
            "state_names": list(ctrl.state_names), "delay": int(ctrl.delay),
            "y_op": [float(v) for v in ctrl.y_op], "u_op": [float(v) for v in ctrl.u_op],
            "x_op": [float(v) for v in ctrl.x_op], "z_op": [float(v) for v in ctrl.z_op],
            "matrices": {k: _matrix(v) for k, v in ctrl.matrices.items()},
            "recipe": _jsonable(ctrl.recipe),
        }
    elif isinstance(ctrl, MPC):
        doc = {
            **head, "kind": "MPC", "Ts": float(ctrl.Ts), "measured": list(ctrl.measured),
            "commands": list(ctrl.commands), "state_names": list(ctrl.state_names),
            "y_op": [float(v) for v in ctrl.estimator.y_op],
            "u_op": [float(v) for v in ctrl.u_op],
            "mpc": _jsonable(ctrl.to_dict()),
            "recipe": _jsonable(getattr(ctrl, "recipe", {})),
        }
    elif isinstance(ctrl, LinearController):
        doc = {
            **head, "kind": "LinearController", "Ts": float(ctrl.Ts),
            "measured": list(ctrl.measured), "commands": list(ctrl.commands),
            "state_names": list(ctrl.state_names),
            "y_op": [float(v) for v in ctrl.y_op], "u_op": [float(v) for v in ctrl.u_op],
            "x0": [float(v) for v in ctrl.x0],
            "matrices": {k: _matrix(getattr(ctrl, k)) for k in _MATRICES},
            "recipe": _jsonable(ctrl.recipe),
        }
    else:
        raise TypeError(f"ctrl must be one of {', '.join(KINDS)}, got {type(ctrl).__name__}")
    doc["plant"] = described
    return doc


def save_controller(ctrl, path, *, plant: LinearModel | None = None) -> Path:
    """Write a controller (linear, exact-output or MPC) to a JSON file.

    Parameters
    ----------
    ctrl : LinearController, ExactOutputController or MPC
        The controller.
    path : str or pathlib.Path
        File to write (``.json``).
    plant : LinearModel, optional
        The linearization it was designed for (its names and operating point are
        stored and checked on loading).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    doc = controller_to_dict(ctrl, plant=plant)
    path = Path(path)
    atomic_write_json(path, doc)
    return path


def _check_plant(doc: dict, plant: LinearModel, path) -> None:
    names = set(plant.model.output_names())
    missing = [m for m in doc["measured"] if m not in names]
    if missing:
        raise ControllerFileError(path, "measured", f"the plant has no output(s) {missing} "
                                  f"that the controller measures; it has {sorted(names)}")
    bad = [c for c in doc["commands"] if c not in plant.inputs]
    if bad:
        raise ControllerFileError(path, "commands", f"the plant has no input(s) {bad}; "
                                  f"inputs are {list(plant.inputs)}")
    stored = doc["plant"]
    if stored is not None:
        if list(plant.states) != stored["states"]:
            raise ControllerFileError(path, "plant.states", f"designed for states "
                                      f"{stored['states']}, the plant has {list(plant.states)}")
        for key, value in (("q0", plant.q0), ("u0", plant.u0)):
            ref = np.asarray(stored[key], dtype=float)
            value = np.asarray(value, dtype=float)
            if ref.shape != value.shape:
                raise ControllerFileError(path, f"plant.{key}", f"has {ref.size} values, the "
                                          f"plant's operating point has {value.size}")
            if not np.allclose(value, ref, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(ref).max())):
                raise ControllerFileError(
                    path, f"plant.{key}", f"designed at {key} = {ref.tolist()}, the plant's "
                    f"operating point is {key} = {value.tolist()}")
    y_op = np.asarray(plant.model.outputs(plant.x0(), doc["measured"]), dtype=float)
    if not np.allclose(y_op, doc["y_op"], rtol=1e-9, atol=1e-12):
        raise ControllerFileError(path, "y_op", f"the controller's y_op {doc['y_op']} differs "
                                  f"from the plant's outputs at its operating point "
                                  f"{y_op.tolist()}")
    u_op = np.array([plant.u0[plant.inputs.index(c)] for c in doc["commands"]])
    if not np.allclose(u_op, doc["u_op"], rtol=1e-9, atol=1e-12):
        raise ControllerFileError(path, "u_op", f"the controller's u_op {doc['u_op']} differs "
                                  f"from the plant's trim {u_op.tolist()}")


def _check_model_params(doc: dict, plant: LinearModel, path) -> None:
    """An exact-output controller's model (its kinematics, dynamics) is the plant's."""
    stored = (doc["plant"] or {}).get("params")
    own = getattr(plant.model, "params", None)
    if stored is None or own is None or not hasattr(own, "as_dict"):
        return
    differ = sorted(k for k, v in own.as_dict().items()
                    if k in stored and not np.isclose(stored[k], v, rtol=1e-12, atol=0))
    if differ:
        raise ControllerFileError(
            path, "plant.params", f"the controller's model (its kinematics and dynamics) "
            f"was designed with other parameters than the plant's: {differ} (stored "
            f"{[stored[k] for k in differ]}, plant {[own.as_dict()[k] for k in differ]})")


def _load_exact(doc: dict, mats: dict, plant, path):
    """An exact-output controller of a checked document (``recipe`` checked there)."""
    if plant is None:
        raise ControllerFileError(path, "", "an exact-output controller needs plant= (a "
                                  "LinearModel whose model gives the exact outputs)")
    x0 = plant.x0()
    if x0.shape != (len(doc["x_op"]),) or not np.allclose(x0, doc["x_op"], rtol=1e-9,
                                                          atol=1e-12):
        raise ControllerFileError(path, "x_op", f"designed at x_op = {doc['x_op']}, the "
                                  f"plant's operating state is {x0.tolist()}")
    outputs = plant.model.output_names()
    missing = [z for z in doc["regulated"] if z not in outputs]
    if missing:
        raise ControllerFileError(path, "regulated", f"the plant's model has no output(s) "
                                  f"{missing}; it has {list(outputs)}")
    _check_model_params(doc, plant, path)
    recipe = doc["recipe"]
    kind = recipe.get("output_map", "exact")
    if kind == "exact":
        output_map = exact_output_map(plant.model, list(doc["regulated"]))
    else:  # "linear" (checked): the dynamics correction alone
        output_map = linear_output_map(mats["Cz"], doc["x_op"], doc["z_op"])
    dynamics = None
    if recipe.get("exact_dynamics", False):
        try:
            dynamics = DynamicsCorrection(plant, doc["commands"])
        except ValueError as exc:
            raise ControllerFileError(path, "commands", str(exc)) from None
    return ExactOutputController(
        mats, output_map, doc["x_op"], doc["z_op"], doc["y_op"], doc["u_op"], doc["Ts"],
        doc["measured"], doc["commands"], doc["regulated"], doc["state_names"],
        doc["delay"], recipe, dynamics=dynamics, output_kind=kind)


def _bare_mpc(doc: dict, path) -> dict:
    """A bare ``MPC.to_dict()`` (checked) as a controller document."""
    check_mpc_table(doc, path, prefix="")
    return {"format": FORMAT, "version": VERSION, "kind": "MPC", "Ts": doc["Ts"],
            "measured": doc["measured"], "commands": doc["commands"],
            "state_names": doc["state_names"], "y_op": doc["y_op"], "u_op": doc["u_op"],
            "mpc": doc, "recipe": None, "plant": None}


def _build(doc: dict, mats: dict, plant, path):
    if doc["kind"] == "MPC":
        mpc = MPC.from_dict(doc["mpc"])
        mpc.recipe = doc["recipe"] or {}
        return mpc
    if doc["kind"] == "ExactOutputController":
        return _load_exact(doc, mats, plant, path)
    return LinearController(
        A=mats["A"], By=mats["By"], Bu=mats["Bu"], C=mats["C"], Dy=mats["Dy"], Du=mats["Du"],
        Ts=doc["Ts"], measured=tuple(doc["measured"]), commands=tuple(doc["commands"]),
        y_op=np.array(doc["y_op"], dtype=float), u_op=np.array(doc["u_op"], dtype=float),
        state_names=tuple(doc["state_names"]), x0=np.array(doc["x0"], dtype=float),
        recipe=doc["recipe"],
    )


def controller_from_dict(doc, *, plant: LinearModel | None = None, source="controller"):
    """Rebuild a controller from :func:`controller_to_dict` (or a bare ``MPC.to_dict``).

    The dictionary is checked against the schema of its kind first
    (:func:`~crane_lti.controllers.file_schema.check_document`).

    Parameters
    ----------
    doc : dict
        The dictionary.
    plant : LinearModel, optional
        If given, the controller's measured signals and commands must exist on it and
        its operating point (stored plant description, ``y_op``, ``u_op``) must match.
        A dictionary without a plant description (``plant`` null) warns
        (:class:`~crane_lti.errors.ControllerFileWarning`): its states and operating
        coordinates cannot be compared.
    source : str, optional
        Where the dictionary came from, for error messages.

    Returns
    -------
    LinearController, ExactOutputController or MPC
        With ``load_warnings``: the messages of the warnings given (a tuple).

    Raises
    ------
    ControllerFileError
        Not a controller description, an unknown version or kind, a key missing, unknown
        or of the wrong type or shape, a plant that does not match, or an exact-output
        controller without ``plant``; naming ``source`` and the dotted key.
    """
    return _from_dict(doc, plant, source)[0]


def _from_dict(doc, plant, path):
    """``(controller, checked document, its matrices)``; see :func:`controller_from_dict`."""
    if isinstance(doc, dict) and doc.get("type") == "mpc":  # a bare MPC.to_dict()
        doc = _bare_mpc(doc, path)
    mats = check_document(doc, path)
    notes = []
    if plant is not None:
        _check_plant(doc, plant, path)
        if doc["plant"] is None:
            notes.append(f"{path}: plant: null (saved without plant=): the plant's states "
                         "and operating coordinates cannot be compared with the "
                         "controller's design; only its signals, y_op and u_op were checked")
            warnings.warn(ControllerFileWarning(notes[-1]), stacklevel=3)
    try:
        ctrl = _build(doc, mats, plant, path)
    except ControllerFileError:
        raise
    except (TypeError, ValueError, np.linalg.LinAlgError) as exc:
        key = "mpc" if doc["kind"] == "MPC" else "matrices"
        raise ControllerFileError(path, key, f"not a valid {doc['kind']} ({exc})") from exc
    ctrl.load_warnings = tuple(notes)
    return ctrl, doc, mats


def _radius_note(doc: dict, mats: dict, path) -> str | None:
    """The message of an unstable controller (spectral radius > 1), or None."""
    A = state_matrix(doc, mats)
    if A is None or A.size == 0:
        return None
    try:
        rho = float(np.max(np.abs(np.linalg.eigvals(A))))
    except np.linalg.LinAlgError as exc:
        raise ControllerFileError(path, "matrices.A", f"the eigenvalues of the controller's "
                                  f"state matrix do not converge ({exc})") from None
    if rho <= 1.0 + RADIUS_TOL:
        return None
    what = "A" if doc["kind"] == "LinearController" else "of its estimator"
    return (f"{path}: the controller is unstable on its own: its state matrix ({what}) has "
            f"spectral radius {rho:.4g} > 1 (legitimate for some designs: the closed loop "
            "decides)")


def load_controller(path, *, plant: LinearModel | None = None):
    """Read a controller file written by :func:`save_controller`.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.
    plant : LinearModel, optional
        If given, the controller's measured signals and commands must exist on it and
        its operating point (stored plant description, ``y_op``, ``u_op``) must match.

    Returns
    -------
    LinearController, ExactOutputController or MPC
        With ``load_warnings``: the messages of the warnings given (a tuple).

    Raises
    ------
    ControllerFileError
        A file that cannot be read, too large (:data:`~.file_schema.MAX_BYTES`) or too
        deeply nested (:data:`~.file_schema.MAX_DEPTH`), not UTF-8 JSON, not a
        controller of the schema of its kind, a plant that does not match, or an
        exact-output controller without ``plant``; naming the file and the dotted key.

    Warns
    -----
    UnstableControllerWarning
        The controller's state matrix has a spectral radius above 1 (the message names
        it and the file).
    ControllerFileWarning
        A file without a plant description loaded for a plant.
    """
    path = Path(path)
    ctrl, doc, mats = _from_dict(read_json(path), plant, str(path))
    note = _radius_note(doc, mats, path)
    if note is not None:
        warnings.warn(UnstableControllerWarning(note), stacklevel=2)
        ctrl.load_warnings = (*ctrl.load_warnings, note)
    return ctrl
