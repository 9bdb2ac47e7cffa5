"""Every command's ``--json`` output is strict JSON: no bare NaN or Infinity, even when a run fails."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from codegen.cli import main
from codegen.outputs import dumps_json


def _strict(text: str):
    def refuse(name):
        raise ValueError(f"not JSON: bare {name}")
    return json.loads(text, parse_constant=refuse)


def test_dumps_json_writes_null_and_says_why():
    import numpy as np
    text = dumps_json({"a": [1.0, math.nan], "b": np.array([np.inf, 2.0]), "c": np.float64(-np.inf), "d": 3})
    d = _strict(text)
    assert d["a"] == [1.0, None] and d["b"] == [None, 2.0] and d["c"] is None and d["d"] == 3
    assert d["null_values"]["count"] == 3 and "$.a[1] (nan)" in d["null_values"]["paths"]
    with pytest.raises(ValueError, match="bare NaN"):
        _strict(json.dumps({"x": math.nan}))   # the parser of the tests refuses what json.dumps allows


CASES = {
    "simulate": ["simulate", "--set", "v_b=0.76", "--perturb", "x=1", "--t-end", "20", "--window", "100"],
    # a solution that explodes: the run fails, its last numbers near overflow
    "simulate_failed": ["simulate", "--model", "linear_dde", "--set", "a=0", "--set", "b=10",
                        "--perturb", "y=1", "--t-end", "100"],
    # dependent tangent vectors: the run fails with status -11 and no exponent averaged
    "lyapunov_failed": ["lyapunov", "--model", "linear_dde", "--set", "a=0", "--set", "b=-1", "--t-end", "50",
                        "--n", "2", "--transient", "5", "--interval", "1"],
    "lyapunov": ["lyapunov", "--set", "v_b=0.76", "--perturb", "x=1", "--t-end", "300", "--n", "1",
                 "--transient", "100"],
    "hopf": ["hopf", "--model", "friction_lugre", "--vary", "v_b", "--range", "0.05", "3", "--set", "Kc=0.5"],
    "orbits": ["orbits", "--vary", "v_b", "--range", "0.55", "0.95", "--set", "Kc=0", "--intervals", "20"],
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_command_json_is_strict(name, capsys):
    rc = main([*CASES[name], "--json"])
    out = capsys.readouterr().out
    d = _strict(out)
    assert isinstance(d, dict)
    if name == "lyapunov_failed":
        assert rc == 1 and d["status"] < 0 and d["exponents"] == [None, None]
        assert d["notes"] and "renormalisations" in d["notes"][0]
    if name == "simulate_failed":
        assert rc == 1 and d["status"] < 0


def test_chart_json_file_and_output_are_strict(tmp_path, capsys):
    png = tmp_path / "c.png"
    rc = main(["chart", "--x", "Kc", "0", "1", "--y", "T", "0.5", "2", "--set", "v_b=0.4", "--labels", "4",
               "--no-certify", "--out", str(png), "--json"])
    assert rc == 0
    _strict(capsys.readouterr().out)
    _strict((tmp_path / "c.json").read_text())
    d = json.loads((tmp_path / "c.json").read_text())
    # fixed parameters apart from the axes, whose values are the grid
    assert "Kc" not in d["params"] and "T" not in d["params"] and d["params"]["v_b"] == 0.4
    assert d["axes"] == {"Kc": [0.0, 1.0], "T": [0.5, 2.0]} and len(d["grid_x"]) == 4


def test_simulate_csv_says_what_its_columns_are(tmp_path, capsys):
    out = tmp_path / "traj.csv"
    assert main(["simulate", "--set", "v_b=0.76", "--set", "Kc=0.2", "--perturb", "x=1", "--t-end", "2",
                 "--out", str(out)]) == 0
    lines = out.read_text().splitlines()
    meta = [ln for ln in lines if ln.startswith("#")]
    assert lines[:4] == meta and lines[4] == "t,x,v,z"
    assert "model friction_lugre" in meta[0] and "Kc=0.2," in meta[1] and "v_b=0.76," in meta[1]
    data = np.loadtxt(out, delimiter=",", skiprows=5)      # as the docs say
    assert data.shape[1] == 4 and data[0, 0] == 0.0
