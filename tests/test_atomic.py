"""The one atomic-write helper: permissions, text, and no temporary file left behind."""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest

from pbmorl.core.atomic import atomic_write, atomic_write_text


def test_text_with_a_mode_and_nothing_left_beside_it(tmp_path):
    path = tmp_path / "token"
    atomic_write_text(path, "sécret", mode=0o600)
    assert path.read_text(encoding="utf-8") == "sécret"
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert os.listdir(tmp_path) == ["token"]


def test_binary_writers_that_take_a_file_handle(tmp_path):
    path = tmp_path / "a.npz"
    atomic_write(path, lambda fh: np.savez(fh, x=np.arange(3)), binary=True)
    with np.load(path) as z:
        np.testing.assert_array_equal(z["x"], [0, 1, 2])


def test_an_interrupted_write_removes_its_temporary_file(tmp_path):
    def interrupted(fh):
        fh.write("part")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(tmp_path / "x.txt", "old")
        atomic_write(tmp_path / "x.txt", interrupted)
    assert os.listdir(tmp_path) == ["x.txt"] and (tmp_path / "x.txt").read_text() == "old"
