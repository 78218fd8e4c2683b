"""Documentation completeness: every public name has a docstring, and the
docstring of every public numerics function names each of its parameters."""

import importlib
import inspect
import pkgutil
import re

import rinscov

SKIP = {"rinscov.truth._kernels"}

PARAMETER_MODULES = [
    "rinscov." + name
    for name in (
        "earth", "frames", "imu", "schemes", "timeline", "fusion",
        "modulation.terms", "modulation.inputs", "modulation.closed", "modulation.quadrature",
        "modulation.claims", "modulation.table", "modulation.dwells",
        "linear.errormodel", "linear.propagate", "linear.budget", "scenario",
        "design.solver", "design.dwells", "design.fusion", "design.position", "linear.modes",
        "linear.outputfusion", "linear.kalman", "linear.loops", "simulation", "io.units", "io.modelfiles",
        "io.scenariofiles", "io.tables", "io.builtin", "gate", "symbolic", "checks", "errors", "display",
        "sweep", "parallel",
    )
]

# Catch-all keyword containers need not be documented by name.
UNNAMED_OK = {"self", "cls", "kw", "kwargs", "overrides"}


def public_modules():
    """Import every public module of the package, in a stable order."""
    yield rinscov
    for info in pkgutil.walk_packages(rinscov.__path__, prefix="rinscov."):
        parts = info.name.split(".")
        if info.name in SKIP or any(part.startswith("_") for part in parts):
            continue
        yield importlib.import_module(info.name)


def public_members(module):
    """Public functions and classes defined in ``module`` itself."""
    for name, obj in vars(module).items():
        if name.startswith("_"):
            continue
        if not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        if getattr(obj, "__module__", None) != module.__name__:
            continue
        yield name, obj


def test_public_names_have_docstrings():
    offenders = []
    for module in public_modules():
        if not inspect.getdoc(module):
            offenders.append(module.__name__)
        for name, obj in public_members(module):
            if not (obj.__doc__ or "").strip():
                offenders.append(f"{module.__name__}.{name}")
    print("\n".join(offenders))
    assert not offenders, f"{len(offenders)} public names lack a docstring:\n" + "\n".join(
        offenders
    )


def undocumented_parameters(func):
    """Parameters of ``func`` that its docstring never names as a word."""
    doc = func.__doc__ or ""
    missing = []
    for param in inspect.signature(func).parameters.values():
        if param.name in UNNAMED_OK:
            continue
        if not re.search(rf"\b{re.escape(param.name)}\b", doc):
            missing.append(param.name)
    return missing


def test_parameters_are_documented():
    offenders = []
    for module_name in PARAMETER_MODULES:
        module = importlib.import_module(module_name)
        for name, obj in public_members(module):
            if not inspect.isfunction(obj):
                continue
            for param in undocumented_parameters(obj):
                offenders.append(f"{module_name}.{name}({param})")
    print("\n".join(offenders))
    assert not offenders, (
        f"{len(offenders)} parameters missing from their docstrings:\n" + "\n".join(offenders)
    )
