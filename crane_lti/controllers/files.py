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

An :class:`~crane_lti.controllers.exact.ExactOutputController` is written with
its estimator matrices and names (kind ``"ExactOutputController"``); loading it needs
``plant=`` (a :class:`LinearModel`), whose model's exact outputs (the kinematics) it
uses for the regulated signals, and, for a controller with ``exact_dynamics`` (matrix
``Hw``), whose model's accelerations it corrects
(:class:`~crane_lti.controllers.exact.DynamicsCorrection`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from crane_lti.analysis.linearization import LinearModel
from crane_lti.checks import check_names
from crane_lti.controllers.exact import (
    DynamicsCorrection,
    ExactOutputController,
    exact_output_map,
    linear_output_map,
)
from crane_lti.controllers.mpc import MPC
from crane_lti.controllers.protocol import LinearController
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

#: Format tag written in every controller file.
FORMAT = "crane_lti.controller"
VERSION = 1
_MATRICES = ("A", "By", "Bu", "C", "Dy", "Du")
#: Controller kinds a file can hold.
KINDS = ("LinearController", "ExactOutputController", "MPC")


class ControllerFileError(ValueError):
    """A controller file that cannot be read, or that does not match the plant."""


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
        raise ControllerFileError(f"{path}: the plant has no output(s) {missing} that the "
                                  f"controller measures; it has {sorted(names)}")
    bad = [c for c in doc["commands"] if c not in plant.inputs]
    if bad:
        raise ControllerFileError(f"{path}: the plant has no input(s) {bad}; inputs are "
                                  f"{list(plant.inputs)}")
    stored = doc.get("plant")
    if stored is not None:
        if list(plant.states) != stored["states"]:
            raise ControllerFileError(f"{path}: designed for states {stored['states']}, the "
                                      f"plant has {list(plant.states)}")
        for key, value in (("q0", plant.q0), ("u0", plant.u0)):
            ref = np.asarray(stored[key], dtype=float)
            if not np.allclose(value, ref, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(ref).max())):
                raise ControllerFileError(
                    f"{path}: designed at {key} = {ref.tolist()}, the plant's operating "
                    f"point is {key} = {np.asarray(value).tolist()}")
    y_op = np.asarray(plant.model.outputs(plant.x0(), doc["measured"]), dtype=float)
    if not np.allclose(y_op, doc["y_op"], rtol=1e-9, atol=1e-12):
        raise ControllerFileError(f"{path}: the controller's y_op {doc['y_op']} differs from "
                                  f"the plant's outputs at its operating point {y_op.tolist()}")
    u_op = np.array([plant.u0[plant.inputs.index(c)] for c in doc["commands"]])
    if not np.allclose(u_op, doc["u_op"], rtol=1e-9, atol=1e-12):
        raise ControllerFileError(f"{path}: the controller's u_op {doc['u_op']} differs from "
                                  f"the plant's trim {u_op.tolist()}")


def _load_exact(doc: dict, mats: dict, plant, path):

    if plant is None:
        raise ControllerFileError(f"{path}: an exact-output controller needs plant= (a "
                                  "LinearModel whose model gives the exact outputs)")
    if not np.allclose(plant.x0(), doc["x_op"], rtol=1e-9, atol=1e-12):
        raise ControllerFileError(f"{path}: designed at x_op = {doc['x_op']}, the plant's "
                                  f"operating state is {plant.x0().tolist()}")
    names = check_names(doc["regulated"], plant.model.output_names(), "regulated output")
    recipe = doc["recipe"]
    if not isinstance(recipe, dict):
        raise ControllerFileError(f"{path}: the recipe of an exact-output controller must be "
                                  f"a table, got {type(recipe).__name__}")
    for key in ("exact_output", "exact_dynamics"):
        if key in recipe and not isinstance(recipe[key], bool):
            raise ControllerFileError(f"{path}: recipe.{key} must be true or false, got "
                                      f"{recipe[key]!r}")
    stored = (doc.get("plant") or {}).get("params")
    own = getattr(plant.model, "params", None)
    if stored is not None and own is not None and hasattr(own, "as_dict"):
        differ = sorted(k for k, v in own.as_dict().items()
                        if k in stored and not np.isclose(stored[k], v, rtol=1e-12, atol=0))
        if differ:
            raise ControllerFileError(
                f"{path}: the controller's model (its kinematics and dynamics) was designed "
                f"with other parameters than the plant's: {differ} (stored "
                f"{[stored[k] for k in differ]}, plant {[own.as_dict()[k] for k in differ]})")
    kind = recipe.get("output_map", "exact")
    if kind == "exact":
        output_map = exact_output_map(plant.model, names)
    elif kind == "linear":  # the dynamics correction alone
        output_map = linear_output_map(mats["Cz"], doc["x_op"], doc["z_op"])
    else:
        raise ControllerFileError(f"{path}: recipe.output_map must be 'exact' or 'linear', "
                                  f"got {kind!r}")
    dynamics = None
    if recipe.get("exact_dynamics", False):
        if "Hw" not in mats:
            raise ControllerFileError(f"{path}: exact_dynamics without the matrix Hw")
        try:
            dynamics = DynamicsCorrection(plant, doc["commands"])
        except ValueError as exc:
            raise ControllerFileError(f"{path}: {exc}") from None
    return ExactOutputController(
        mats, output_map, doc["x_op"], doc["z_op"], doc["y_op"], doc["u_op"], doc["Ts"],
        doc["measured"], doc["commands"], doc["regulated"], doc["state_names"],
        doc["delay"], recipe, dynamics=dynamics, output_kind=kind)


def controller_from_dict(doc, *, plant: LinearModel | None = None, source="controller"):
    """Rebuild a controller from :func:`controller_to_dict` (or a bare ``MPC.to_dict``).

    Parameters
    ----------
    doc : dict
        The dictionary.
    plant : LinearModel, optional
        If given, the controller's measured signals and commands must exist on it and
        its operating point (stored plant description, ``y_op``, ``u_op``) must match.
    source : str, optional
        Where the dictionary came from, for error messages.

    Returns
    -------
    LinearController, ExactOutputController or MPC

    Raises
    ------
    ControllerFileError
        Not a controller description, an unknown version or kind, a plant that does not
        match, or an exact-output controller without ``plant``.
    """

    path = source
    if isinstance(doc, dict) and doc.get("type") == "mpc":  # a bare MPC.to_dict()
        doc = {"format": FORMAT, "version": VERSION, "kind": "MPC", "Ts": doc.get("Ts"),
               "measured": doc.get("measured"), "commands": doc.get("commands"),
               "y_op": doc.get("y_op"), "u_op": doc.get("u_op"), "mpc": doc, "plant": None}
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ControllerFileError(f"{path}: not a crane_lti controller file (format tag "
                                  f"{doc.get('format') if isinstance(doc, dict) else None!r})")
    if doc.get("version") != VERSION or doc.get("kind") not in KINDS:
        raise ControllerFileError(f"{path}: unsupported version {doc.get('version')!r} or kind "
                                  f"{doc.get('kind')!r} (this reads version {VERSION}, "
                                  f"{', '.join(KINDS)})")
    if plant is not None:
        _check_plant(doc, plant, path)
    if doc["kind"] == "MPC":
        try:
            mpc = MPC.from_dict(doc["mpc"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ControllerFileError(f"{path}: not a valid MPC description ({exc})") from exc
        mpc.recipe = doc.get("recipe") or {}
        return mpc
    mats = {k: np.array(m["data"], dtype=float).reshape(m["shape"])
            for k, m in doc["matrices"].items()}
    if doc["kind"] == "ExactOutputController":
        return _load_exact(doc, mats, plant, path)
    return LinearController(
        A=mats["A"], By=mats["By"], Bu=mats["Bu"], C=mats["C"], Dy=mats["Dy"], Du=mats["Du"],
        Ts=doc["Ts"], measured=tuple(doc["measured"]), commands=tuple(doc["commands"]),
        y_op=np.array(doc["y_op"], dtype=float), u_op=np.array(doc["u_op"], dtype=float),
        state_names=tuple(doc["state_names"]), x0=np.array(doc["x0"], dtype=float),
        recipe=doc["recipe"],
    )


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

    Raises
    ------
    ControllerFileError
        Not a controller file, an unknown version, a plant that does not match, or an
        exact-output controller without ``plant``.
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ControllerFileError(f"{path}: not a JSON controller file ({exc})") from exc
    return controller_from_dict(doc, plant=plant, source=str(path))
