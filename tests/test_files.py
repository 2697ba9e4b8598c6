"""The writers' JSON values (fakirplane.io.files): numpy's and Python's numbers give the same
text, and a process writing plain values does not load numpy for it."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from fakirplane.io.files import json_text


def test_numpy_and_python_values_give_the_same_json():
    plain = {"x": 1.23456789012, "n": 3, "flag": True, "v": [1.5, None], "inf": None}
    numpy = {
        "x": np.float64(1.23456789012),
        "n": np.int64(3),
        "flag": np.bool_(True),
        "v": np.array([1.5, np.nan]),
        "inf": np.float32("inf"),
    }
    assert json_text(numpy) == json_text({**plain, "v": [1.5, float("nan")], "inf": float("inf")})
    assert json_text(numpy) == json_text(plain)
    assert '"flag": true' in json_text(numpy) and '"n": 3,' in json_text(numpy)


def test_writing_plain_json_does_not_import_numpy(tmp_path):
    """The provenance job writes only plain values; numpy cost it 0.17 s of CPU to import."""
    code = (
        "import sys\n"
        "from fakirplane.io.files import write_json\n"
        f"write_json({str(tmp_path / 'p.json')!r}, {{'a': 1.5, 'b': [True, None]}})\n"
        "print('numpy' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False"], out.stdout + out.stderr
    assert (tmp_path / "p.json").read_text() == json_text({"a": 1.5, "b": [True, None]})
