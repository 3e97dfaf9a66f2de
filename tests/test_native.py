"""ftarm.native: what compiled code writes to descriptors 1 and 2, caught and told in one line."""

from __future__ import annotations

import os

import pytest

from ftarm.native import captured_output, native_problem


def test_output_on_the_descriptors_is_caught(capfd: pytest.CaptureFixture[str]) -> None:
    with captured_output() as captured:
        os.write(1, b"from C, on stdout\n")
        os.write(2, b"Error:   joint 'j3' is not unique.\n")
    assert "from C, on stdout" in captured.text
    assert "joint 'j3' is not unique" in captured.text
    out, err = capfd.readouterr()
    assert out == "" and err == ""  # nothing reached the real descriptors


def test_the_descriptors_come_back_after_an_exception(capfd: pytest.CaptureFixture[str]) -> None:
    before = (os.fstat(1).st_ino, os.fstat(2).st_ino)
    with pytest.raises(RuntimeError), captured_output() as captured:
        os.write(2, b"Error: broken\n")
        raise RuntimeError("the parser threw")
    assert "Error: broken" in captured.text
    assert (os.fstat(1).st_ino, os.fstat(2).st_ino) == before
    os.write(1, b"after\n")
    assert capfd.readouterr().out == "after\n"


def test_the_problem_is_the_first_error_line() -> None:
    urdfdom = (
        "Error:   Unable to parse component [nan] to a double (while parsing a vector value)\n"
        "         at line 105 in /project/urdfdom/urdf_parser/src/pose.cpp\n"
        "Error:   Malformed parent origin element for joint [j3]\n"
        "         at line 508 in /project/urdfdom/urdf_parser/src/joint.cpp\n"
    )
    assert native_problem(urdfdom) == (
        "Unable to parse component [nan] to a double (while parsing a vector value)"
    )
    assimp = (
        "From file: /project/src/mesh_loader/assimp.cpp\n"
        "in function: void coal::internal::Loader::load(const std::string&)\n"
        "at line: 91\n"
        "message: Could not load resource /x/notes.stl\n"
        'No suitable reader found for the file format of file "/x/notes.stl".\n'
        "Hint: the mesh directory may be wrong.\n"
    )
    assert native_problem(assimp) == (
        "Could not load resource /x/notes.stl: No suitable reader found for the file format "
        'of file "/x/notes.stl"'
    )
    assert native_problem("", "fallback") == "fallback"
