"""Atomic file writes."""

import os

import pytest

from sstopt.io import atomic_write_bytes, atomic_write_text


def test_atomic_write_replaces_the_whole_file(tmp_path):
    path = tmp_path / "a.txt"
    atomic_write_text(path, "first")
    atomic_write_text(path, "second, longer")
    assert path.read_text() == "second, longer"
    atomic_write_bytes(path, b"\x00\x01")
    assert path.read_bytes() == b"\x00\x01"
    assert os.listdir(tmp_path) == ["a.txt"]


def test_failed_write_leaves_no_temp_file_and_keeps_the_old(tmp_path):
    path = tmp_path / "keep.txt"
    path.write_text("old")
    with pytest.raises(TypeError):
        atomic_write_bytes(path, "not bytes")  # type: ignore[arg-type]
    assert path.read_text() == "old"
    assert os.listdir(tmp_path) == ["keep.txt"]
    with pytest.raises(OSError):
        atomic_write_text(tmp_path / "missing_dir" / "x.txt", "x")
