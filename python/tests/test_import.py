"""The import surface, the stubs and the package data."""

import ast
import inspect
import pathlib

import rememnav
from rememnav import _native

PACKAGE = pathlib.Path(rememnav.__file__).parent


def stub_tree():
    return ast.parse((PACKAGE / "_native.pyi").read_text())


def stub_members():
    """{name: set of member names (classes) or None (functions, values)} from the stubs."""
    members = {}
    for node in stub_tree().body:
        if isinstance(node, ast.ClassDef):
            names = set()
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    names.add(item.name)
                elif isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                    names.add(item.target.id)
            members[node.name] = names
        elif isinstance(node, ast.FunctionDef):
            members[node.name] = None
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            members[node.target.id] = None
    return members


def public(cls):
    names = {n for n in vars(cls) if not n.startswith("_")}
    if "__init__" in vars(cls) or "__new__" in vars(cls):
        names.add("__init__")
    return names


def test_every_native_name_is_in_the_stubs_and_back():
    stubs = stub_members()
    native = {n for n in dir(_native) if not n.startswith("_")} | {"__version__"}
    stubbed = set(stubs) - {"Action"}  # `Action` is a typing alias of the stubs only
    assert native == stubbed


def test_every_class_member_matches_the_stubs():
    stubs = stub_members()
    for name, members in stubs.items():
        if members is None or name == "Action":
            continue
        cls = getattr(_native, name)
        if issubclass(cls, BaseException):
            assert members <= {"kind"}, name
            continue
        actual = public(cls)
        actual.discard("__init__")
        declared = {m for m in members if not m.startswith("__")}
        assert actual == declared, f"{name}: native {sorted(actual - declared)}, stubs only {sorted(declared - actual)}"


def test_stub_signatures_name_the_native_parameters():
    # Functions: the stub's parameters are the native text signature's.
    for node in stub_tree().body:
        if isinstance(node, ast.FunctionDef):
            stub = [a.arg for a in node.args.args + node.args.kwonlyargs]
            native = list(inspect.signature(getattr(_native, node.name)).parameters)
            assert stub == native, node.name


def test_package_exports_and_marker():
    for name in rememnav.__all__:
        assert hasattr(rememnav, name), name
    assert (PACKAGE / "py.typed").is_file()
    assert rememnav.__version__ == _native.__version__
    assert rememnav.Simulator.__module__ == "rememnav._native"
    assert "six views" in rememnav.Observation.__doc__


def test_exception_hierarchy_and_kinds():
    assert issubclass(rememnav.RememnavError, Exception)
    for cls, kind in [
        (rememnav.SimulatorError, "environment"),
        (rememnav.SceneFileError, "environment"),
        (rememnav.AgentError, "agent"),
        (rememnav.BackendError, "backend"),
        (rememnav.BackendTransientError, "backend_transient"),
        (rememnav.SetupError, "setup"),
    ]:
        assert issubclass(cls, rememnav.RememnavError)
        assert cls.kind == kind
    assert issubclass(rememnav.SceneFileError, rememnav.SimulatorError)
    assert issubclass(rememnav.BackendTransientError, rememnav.BackendError)
