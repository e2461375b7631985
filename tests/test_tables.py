"""profiles.tables: the one reader of delimited text tables (issue 21), on known inputs."""
import numpy as np
import pytest

from profiles.errors import InputError
from profiles.tables import read_columns, read_two_columns


def _file(tmp_path, text, name="t.txt", encoding="utf-8"):
    p = tmp_path / name
    p.write_bytes(text.encode(encoding))
    return p


def test_two_columns_mixed_delimiters_header_comments(tmp_path):
    p = _file(tmp_path, "\ufeff# comment \u00b0\n% other\n// third\nx [m], y [m]\n1, 2\n\n3; 4\n5\t6\n7 8\n")
    t = read_two_columns(p, ("a", "b"), what="a table")
    np.testing.assert_array_equal(t.values, [[1, 2], [3, 4], [5, 6], [7, 8]])
    assert t.lines == (5, 7, 8, 9) and t.header_line == 4 and t.names == ("x [m]", "y [m]")
    assert t.where(1, 1) == f"{p}, line 7, column 2 ('y [m]')"


def test_latin1_is_read_binary_and_missing_files_refused(tmp_path):
    p = _file(tmp_path, "# 20 \u00b0C\n1 2\n3 4\n", encoding="latin-1")
    np.testing.assert_array_equal(read_two_columns(p, ("a", "b"), what="x").values, [[1, 2], [3, 4]])
    b = tmp_path / "b.bin"
    b.write_bytes(b"\x00\xff" * 8)
    with pytest.raises(InputError, match=r"b.bin: binary file; expected a two-column thing$"):
        read_two_columns(b, ("a", "b"), what="a two-column thing")
    with pytest.raises(InputError, match=r"absent.txt: cannot read file"):
        read_two_columns(tmp_path / "absent.txt", ("a", "b"), what="x")


@pytest.mark.parametrize("text, message", [
    ("1 2\n3 x\n", r"line 2, column 2 \('b'\): expected a number, got 'x'"),
    ("1 2\ninf 4\n", r"line 2, column 1 \('a'\): expected a finite number, got 'inf'"),
    ("1 2\n3 nan\n", r"line 2, column 2 \('b'\): expected a finite number, got 'nan'"),
    ("1 2\n3 4 5\n", r"line 2: expected 2 columns \(a, b\), found 3"),
    ("1 2\n", r"expected at least 2 data lines \(a, b\), found 1"),
])
def test_errors_name_file_line_column_and_expected(tmp_path, text, message):
    p = _file(tmp_path, text)
    with pytest.raises(InputError, match=message) as err:
        read_two_columns(p, ("a", "b"), what="x")
    assert str(err.value).startswith(str(p))


def test_free_width_columns_missing_values_and_selection(tmp_path):
    p = _file(tmp_path, "0,1,,9\n1,2,3,9\n")
    t = read_columns(p, ("d", "e"), what="x", fixed=False, allow_missing=(1, 2))
    assert t.names == ("d", "e1", "e2", "e3")
    np.testing.assert_array_equal(np.isnan(t.values), [[False, False, True, False], [False] * 4])
    with pytest.raises(InputError, match=r"line 1, column 3 \('e2'\): expected a finite number, got a missing value"):
        read_columns(p, ("d", "e"), what="x", fixed=False, allow_missing=(1,))
    sel = read_columns(p, ("d", "e"), what="x", fixed=False, columns=(0, 3))
    np.testing.assert_array_equal(sel.values, [[0, 9], [1, 9]])
    assert sel.where(0, 1) == f"{p}, line 1, column 4 ('e1')"
