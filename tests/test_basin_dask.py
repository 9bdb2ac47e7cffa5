"""Basin stability on a real Dask cluster (scheduler and two worker processes), by the documented address.

The samples are seeded and each is one deterministic compiled call, so the labels and
fractions on the cluster must be those of local threads exactly.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("dask.distributed")

from codegen.sweep.basin import basin_map, basin_stability  # noqa: E402
from tests.test_dask import _no_default_client, cluster  # noqa: E402, F401  (the fixture)

P = {"Kc": 0.0, "v_b": 0.76}
AMP = {"x": 0.6, "v": 0.6}


def test_samples_and_map_on_the_cluster_equal_local_threads(cluster):  # noqa: F811
    address, _ = cluster
    kw = dict(samples=8, amplitude={"x": 0.3, "v": 0.3}, seed=4, margin_rays=0)
    local = basin_stability("friction_lugre", P, workers=2, **kw)
    remote = basin_stability("friction_lugre", P, scheduler=address, chunk=3, **kw)
    assert _no_default_client()
    assert remote.labels.tolist() == local.labels.tolist()
    assert remote.fractions == local.fractions and remote.margin_samples == local.margin_samples
    assert {"equilibrium", "cycle0"} <= set(local.labels)
    grid = dict(x=("v_b", 0.5, 0.9, 2), y=("Kc", 0.0, 0.5, 1), samples=4, amplitude=AMP, margin_rays=0)
    ml = basin_map("friction_lugre", {"T": 1.0}, workers=2, **grid)
    mr = basin_map("friction_lugre", {"T": 1.0}, scheduler=address, **grid)
    np.testing.assert_array_equal(ml.fraction.values, mr.fraction.values)
    assert ml.attrs["sweep_id"] == mr.attrs["sweep_id"]
