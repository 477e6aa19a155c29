"""The per-step CSV writer (runner.write_columns_csv, formatted by the core) writes what pandas'
to_csv writes with the same format, byte for byte: the report recomputes every metric from these
files, so a float must read back as the run recorded it."""
import numpy as np
import pandas as pd
import pytest

from canopy_mcl.experiments.runner import write_columns_csv


def test_the_csv_is_pandas_to_csv_byte_for_byte(tmp_path):
    rng = np.random.default_rng(3)
    n = 2000
    real = rng.normal(0, 50, n) * 10.0 ** rng.integers(-12, 12, n)
    real[::17] = np.nan
    real[5], real[6], real[7], real[8] = np.inf, -np.inf, -0.0, 0.0
    columns = {"t": np.arange(n) / 30.0, "x": real, "count": rng.integers(-5, 20000, n),
               "flag": rng.random(n) < 0.5, "small": rng.random(n).astype(np.float32) * 1e-7}
    ours = tmp_path / "ours.csv"
    write_columns_csv(ours, columns)
    reference = pd.DataFrame({k: (v.astype(int) if v.dtype == bool else v) for k, v in columns.items()})
    expected = reference.to_csv(index=False, float_format="%.9g", na_rep="", lineterminator="\n")
    assert ours.read_text() == expected
    back = pd.read_csv(ours)
    np.testing.assert_array_equal(back["count"].values, columns["count"])
    np.testing.assert_allclose(back["x"].values, real, rtol=1e-8, equal_nan=True)


def test_columns_of_other_lengths_are_refused(tmp_path):
    with pytest.raises(ValueError, match="'b' has 3 rows, the first 2"):
        write_columns_csv(tmp_path / "bad.csv", {"a": np.zeros(2), "b": np.zeros(3)})
