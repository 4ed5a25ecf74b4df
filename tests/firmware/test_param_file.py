"""FileParamStorage: atomic replace, crash leaves the old content."""
import os

import pytest

from fcsim.param_file import FileParamStorage
from firmware_model.hal import ParamStorage


def test_param_file_absent_loads_none(tmp_path):
    assert FileParamStorage(tmp_path / "params.json").load() is None


def test_param_file_round_trip_and_overwrite(tmp_path):
    st = FileParamStorage(tmp_path / "params.json")
    st.save(b"first")
    st.save(b"second")
    assert st.load() == b"second"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["params.json"]


def test_param_file_implements_protocol(tmp_path):
    assert isinstance(FileParamStorage(tmp_path / "p"), ParamStorage)


def test_param_file_crash_before_replace_keeps_old_content(tmp_path, monkeypatch):
    st = FileParamStorage(tmp_path / "params.json")
    st.save(b"old content")
    written = {}

    def crash(src, dst):
        written["tmp"] = open(src, "rb").read()  # the temp file was fully written
        raise OSError("simulated power loss during rename")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError, match="simulated power loss"):
        st.save(b"new content")
    monkeypatch.undo()
    assert written["tmp"] == b"new content"
    assert st.load() == b"old content"
    assert not (tmp_path / "params.json.tmp").exists()


def test_param_file_crash_during_write_keeps_old_content(tmp_path, monkeypatch):
    st = FileParamStorage(tmp_path / "params.json")
    st.save(b"old content")

    def crash(fd):
        raise OSError("simulated crash in fsync")

    monkeypatch.setattr(os, "fsync", crash)
    with pytest.raises(OSError):
        st.save(b"new content that never lands")
    monkeypatch.undo()
    assert st.load() == b"old content"


def test_param_file_missing_directory_raises(tmp_path):
    with pytest.raises(OSError):
        FileParamStorage(tmp_path / "nope" / "params.json").save(b"x")
