"""Paths that cannot alias (issue 22, item 1): a file a command writes is never a file it reads or another it writes."""
import os

import pytest

from cosim.errors import CosimError
from cosim.outputs import check_distinct


@pytest.fixture
def ssp_file(tmp_path):
    path = tmp_path / "system.ssp"
    path.write_bytes(b"PK")
    return path


@pytest.mark.parametrize("spelling", ["same", "hard link", "symbolic link", "dot-dot"])
def test_a_written_file_that_is_an_input_is_refused_whatever_its_spelling(tmp_path, ssp_file, spelling):
    if spelling == "same":
        alias = ssp_file
    elif spelling == "hard link":
        alias = tmp_path / "hard.ssp"
        os.link(ssp_file, alias)
    elif spelling == "symbolic link":
        alias = tmp_path / "soft.ssp"
        alias.symlink_to(ssp_file)
    else:
        alias = tmp_path / "missing" / ".." / ssp_file.name
    with pytest.raises(CosimError, match=r"^--checkpoint .*: the same file as SSP .*system.ssp, which this "
                                         r"command reads; choose another path$"):
        check_distinct([("SSP", ssp_file)], [("results", tmp_path / "r.csv"), ("--checkpoint", alias)])


def test_two_written_files_that_are_one_are_refused(tmp_path):
    with pytest.raises(CosimError, match=r"^--checkpoint .*r.csv.partial: the same file as results stream "
                                         r".*r.csv.partial, which this command also writes"):
        check_distinct([], [("results", tmp_path / "r.csv"), ("results stream", tmp_path / "r.csv.partial"),
                            ("--checkpoint", tmp_path / "sub" / ".." / "r.csv.partial")])


def test_a_file_written_inside_an_input_file_is_refused(tmp_path, ssp_file):
    with pytest.raises(CosimError, match=r"^--out .*system.ssp/r.csv: inside SSP .*system.ssp, which is a file"):
        check_distinct([("SSP", ssp_file)], [("--out", ssp_file / "r.csv")])


def test_distinct_paths_pass_and_a_folder_may_hold_its_inputs(tmp_path, ssp_file):
    # results beside the .ssp they come from are the usual case, not an alias
    check_distinct([("SSP", ssp_file)], [("results", tmp_path / "r.csv"), ("results stream", tmp_path / "r.csv.partial"),
                                         ("figure", tmp_path / "r.png"), ("--checkpoint", tmp_path / "r.ckpt")])
