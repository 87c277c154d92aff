"""Every public function and method documents each of its parameters (numpydoc)."""

import inspect
import re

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
    if inspect.isclass(doc_owner):  # inherited fields are documented by the base classes
        doc = "\n".join(inspect.getdoc(k) or "" for k in doc_owner.__mro__
                         if k.__module__.startswith("crane_lti"))
    missing = [p for p in params if not documents(doc, p)]
    assert not missing, f"{name}: parameters not documented: {missing}"


def documents(doc: str, name: str) -> bool:
    """Whether a numpydoc line ``name : type`` (or ``a, name : type``) documents name."""
    other = r"\*{0,2}\w+"
    pat = (rf"^\s*(?:{other}\s*,\s*)*\*{{0,2}}{re.escape(name)}(?:\s*,\s*{other})*"
           rf"\s*(?::|$)")
    return re.search(pat, doc, flags=re.M) is not None


def test_documents_matches_parameter_lines_only():
    doc = "Parameters\n----------\nalpha, beta : float\n    The rtol of x.\n**options\n"
    assert documents(doc, "alpha") and documents(doc, "beta") and documents(doc, "options")
    assert not documents(doc, "rtol") and not documents(doc, "x") and not documents(doc, "al")
