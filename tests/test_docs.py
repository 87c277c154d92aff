"""Every public function and method documents each of its parameters (numpydoc)."""

import inspect

import pytest

import crane_lti


def _public_callables():
    seen = set()
    for name in crane_lti.__all__:
        obj = getattr(crane_lti, name)
        if inspect.isfunction(obj):
            yield name, obj, obj
        elif inspect.isclass(obj):
            init_module = getattr(obj.__init__, "__module__", None) or ""
            if init_module.startswith("crane_lti") or hasattr(obj, "__dataclass_fields__"):
                yield f"{name}.__init__", obj, obj.__init__
            for klass in obj.__mro__:
                if not klass.__module__.startswith("crane_lti"):
                    continue
                for mname, meth in vars(klass).items():
                    if mname.startswith("_") or not inspect.isfunction(meth) or meth in seen:
                        continue
                    seen.add(meth)
                    yield f"{klass.__name__}.{mname}", meth, meth


CASES = list(_public_callables())


@pytest.mark.parametrize("name,doc_owner,func", CASES, ids=[c[0] for c in CASES])
def test_every_parameter_is_documented(name, doc_owner, func):
    doc = inspect.getdoc(doc_owner) or ""
    assert doc, f"{name} has no docstring"
    params = [
        p.name
        for p in inspect.signature(func).parameters.values()
        if p.name not in ("self", "cls")
    ]
    if not params:
        return
    section = "Attributes" if inspect.isclass(doc_owner) else "Parameters"
    assert section in doc or "Parameters" in doc, f"{name}: no {section} section"
    missing = [p for p in params if p not in doc]
    assert not missing, f"{name}: parameters not documented: {missing}"
