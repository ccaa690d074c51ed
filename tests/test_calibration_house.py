"""The calibration modules and the point uncertainty as a newcomer reads them (issue 25).

Read from the source, independently of the code it checks: no function over 150 lines, no
private name imported from another mvfactor module, and the camera covariance
(``calibration.uncertainty``) below the point uncertainty, never importing it back (lazy
imports inside functions count).
"""

import ast
from pathlib import Path

import pytest

import mvfactor

PACKAGE = Path(mvfactor.__file__).parent
MODULES = {
    f"mvfactor.calibration.{name}": PACKAGE / "calibration" / f"{name}.py"
    for name in ("bundle", "selfcal", "start", "uncertainty", "selection", "quality",
                 "pinhole", "known")
} | {"mvfactor.point_uncertainty": PACKAGE / "point_uncertainty.py"}  # fmt: skip


def imported(path):
    """(module, name) of every ``from mvfactor... import name`` in the file, lazy ones too."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found += [(node.module, alias.name) for alias in node.names]
        elif isinstance(node, ast.Import):
            found += [(alias.name, None) for alias in node.names]
    return [(module, name) for module, name in found if module.startswith("mvfactor")]


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_function_over_150_lines(module):
    tree = ast.parse(MODULES[module].read_text())
    long = [
        (node.name, node.end_lineno - node.lineno + 1)
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
        and node.end_lineno - node.lineno + 1 > 150
    ]
    assert long == []


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_private_name_from_another_module(module):
    private = [
        (source, name)
        for source, name in imported(MODULES[module])
        if name and name.startswith("_") and not name.startswith("__") and source != module
    ]
    assert private == []


def test_the_camera_covariance_does_not_import_the_point_uncertainty():
    sources = {source for source, _ in imported(MODULES["mvfactor.calibration.uncertainty"])}
    assert "mvfactor.point_uncertainty" not in sources
    # and every module the covariance imports stays clear of it too
    for source in sources & set(MODULES):
        assert "mvfactor.point_uncertainty" not in {m for m, _ in imported(MODULES[source])}


def test_the_propagation_is_one_function_under_both_names():
    from mvfactor.calibration import uncertainty
    from mvfactor.point_uncertainty import propagate

    assert propagate is uncertainty.propagate
