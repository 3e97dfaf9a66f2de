"""Tests of the restricted xacro evaluator: a robot description never runs code.

The attacks are real: the first test shows that the ``xacro`` package on its own runs the
payload (it creates a file), and the others that ftarm, reading the same file, refuses it with
one line and creates nothing. Benign expressions give what xacro's own evaluator gives.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
from cli_helpers import run

import ftarm
from ftarm.description.xacro_expressions import (
    RefusedExpression,
    _callables,
    evaluate,
    restricted_xacro,
)
from ftarm.exceptions import ModelError

ARM = """<?xml version="1.0"?>
<robot name="arm1" xmlns:xacro="http://www.ros.org/wiki/xacro">
  {properties}
  <link name="world"/><link name="link1"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="world"/><child link="link1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="1" velocity="1"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="link1"/><child link="tip"/>
    <origin xyz="{reach} 0 0"/></joint>
</robot>
"""

# Reaches os.system without typing a name that begins with "__" (xacro's only guard): the
# globals of one of xacro's own functions, through python.vars and python.type.
ESCAPE = """
  <xacro:property name="fn" value="${{xacro.load_yaml}}"/>
  <xacro:property name="d" value="${{python.vars(python.type(fn))['_' + '_globals_' + '_']}}"/>
  <xacro:property name="get" value="${{python.vars(python.type(d))['_' + '_get_' + '_']}}"/>
  <xacro:property name="x" value="${{get(d, fn)['os'].system('touch {marker}')}}"/>
"""


def _xacro(tmp_path: Path, reach: str, properties: str = "") -> Path:
    path = tmp_path / "arm1.urdf.xacro"
    path.write_text(ARM.format(properties=properties, reach=reach))
    return path


def test_plain_xacro_runs_the_payload(tmp_path: Path) -> None:
    """The threat is real: the xacro package alone runs the shell command."""
    marker = tmp_path / "ran"
    path = _xacro(tmp_path, "${x}", ESCAPE.format(marker=marker))
    code = f"import xacro; xacro.process_file({str(path)!r})"
    subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=600)
    assert marker.exists()


def test_ftarm_refuses_the_payload_in_one_line(tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    path = _xacro(tmp_path, "${x}", ESCAPE.format(marker=marker))
    with pytest.raises(ModelError, match=r"does not evaluate 'python\.vars'") as error:
        ftarm.load_arm(path)
    assert "\n" not in str(error.value)
    assert not marker.exists()


def test_cli_refuses_the_payload(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    marker = tmp_path / "ran"
    path = _xacro(tmp_path, "${x}", ESCAPE.format(marker=marker))
    code, out, err = run(capsys, "audit", "--urdf", str(path))
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("ftarm: error: xacro cannot expand")
    assert not marker.exists()


@pytest.mark.parametrize(
    ("expression", "refused"),
    [
        ("python.type(1)", "'python.type'"),
        ("python.vars(math)", "'python.vars'"),
        ("xacro.load_yaml.x", "attribute '.x' of a function"),
        ("'x'.format(1)", "attribute '.format'"),
        ("'x'.format_map(1)", "attribute '.format_map'"),
        ("(lambda: 1)()", "a lambda"),
        ("[c for c in 'ab']", "a comprehension"),
        ("(c for c in 'ab')", "a generator expression"),
        ("(y := 1)", "an assignment"),
        ("len(*['a'])", "'*' arguments"),
        ("math.pi.real", "attribute '.real' of a float"),
        ("xacro.arg.x", "attribute '.x' of a function"),
        ("python.len.x", "attribute '.x' of a builtin"),
        ("math._x", "'math._x'"),
        ("(1).bit_length()", "attribute '.bit_length' of a int"),
    ],
)
def test_constructs_outside_the_allowed_set_are_refused(
    tmp_path: Path, expression: str, refused: str
) -> None:
    path = _xacro(tmp_path, f"${{{expression}}}")
    with pytest.raises(ModelError, match="does not evaluate") as error:
        ftarm.load_arm(path)
    assert refused in str(error.value)


@pytest.mark.parametrize(
    "expression",
    [
        "'x' * 10**7",
        "[0] * 10**7",
        "10**10**10",
        "2**5000",
        "1 << 100000",
        "'%099999999d' % 1",
        "f'{1:099999999}'",
        "math.factorial(10**6)",
        "list(range(10**8))",
        "'a'.zfill(10**9)",
        "('a' * 1000).replace('a', 'b' * 10000)",
    ],
)
def test_expressions_that_build_too_much_are_refused(expression: str) -> None:
    symbols = _symbols()
    with pytest.raises(RefusedExpression):
        evaluate(expression, symbols, _callables(symbols))


def test_eval_substitution_has_no_builtins(tmp_path: Path) -> None:
    """``$(eval ...)`` runs with Python's builtins in xacro; in ftarm it has none."""
    path = _xacro(tmp_path, "$(eval open)")
    with pytest.raises(ModelError, match="name 'open' is not defined"):
        ftarm.load_arm(path)
    arm = ftarm.load_arm(_xacro(tmp_path, "$(eval 0.1 * 3 + extra)", _ARG))
    assert arm.kin.xml is not None and 'xyz="0.30000000000000004 0 0"' in arm.kin.xml


_ARG = '<xacro:arg name="extra" default="0"/>'

BENIGN = [
    "pi / 2",
    "-pi",
    "radians(90)",
    "math.sqrt(2) * 0.5",
    "sqrt(3) / 3",
    "2 ** 10",
    "7 // 2 + 7 % 2",
    "'left_' + 'arm'",
    "'%s_link' % 'base'",
    "'%.3f' % 0.5",
    "f'{0.25:.2f} 0 0'",
    "0.1 if 1 > 0 else 0.2",
    "not (1 == 2) and 3 or 4",
    "1 < 2 < 3",
    "'a' in 'abc'",
    "[1, 2, 3][1]",
    "(1, 2, 3)[-1]",
    "'abcdef'[1:4:2]",
    "{'a': 1}['a']",
    "len('four')",
    "str(0.5) + ' 0 0'",
    "float('1.5') * int('2')",
    "round(2.675, 2)",
    "python.abs(-2) + min(1, 2) + max([3, 4])",
    "sorted([3, 1, 2])",
    "python.sum(python.range(5))",
    "list(map(str, [1, 2]))",
    "' '.join(['0', '0', '1'])",
    "'A_B'.lower().split('_')",
    "'{}'.upper()",
    "xacro.tokenize('a b,c')",
    "math.atan2(1, 1)",
    "math.pi",
    "degrees(pi)",
    "True and False",
    "~5",
    "prop * 2",
    "'yes' if flag else 'no'",
]


def _symbols() -> object:
    import xacro

    table = xacro.Table(xacro._global_symbols)
    table["prop"] = "0.25"
    table["flag"] = "true"
    return table


@pytest.mark.parametrize("expression", BENIGN)
def test_benign_expressions_give_what_xacro_gives(expression: str) -> None:
    import xacro

    symbols = _symbols()
    expected = xacro.safe_eval(expression, _symbols())
    got = evaluate(expression, symbols, _callables(symbols))
    assert got == expected
    assert type(got) is type(expected)


def test_evaluators_are_restored_after_an_expansion(tmp_path: Path) -> None:
    import xacro
    import xacro.substitution_args as substitution_args

    before = (xacro.safe_eval, substitution_args._eval)
    with pytest.raises(ModelError):
        ftarm.load_arm(_xacro(tmp_path, "${python.type(1)}"))
    ftarm.load_arm(_xacro(tmp_path, "${0.2 * 2}"))
    assert (xacro.safe_eval, substitution_args._eval) == before
    with restricted_xacro():
        assert xacro.safe_eval is not before[0]
    assert xacro.safe_eval is before[0]


def test_a_published_xacro_expands_the_same(tmp_path: Path) -> None:
    """example-robot-data's hector quadrotor xacro: the same XML as xacro's own evaluator."""
    import xacro

    from ftarm.arm.registry import example_robot_data_dir

    path = example_robot_data_dir() / "hector_description/robots/quadrotor_base.urdf.xacro"
    plain = xacro.process_file(str(path)).toxml()
    with restricted_xacro():
        restricted = xacro.process_file(str(path)).toxml()
    assert restricted == plain


def test_math_is_xacros_math() -> None:
    symbols = _symbols()
    assert evaluate("pi", symbols, _callables(symbols)) == math.pi
