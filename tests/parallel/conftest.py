"""Shared fixtures of the parallel tests: a Dask LocalCluster and a small predict study."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.predict.synth import make_study
from tests.predict.synth import write_tracks as write_predict_tracks


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as c:
        yield c


@pytest.fixture(scope="module")
def predict_tracks(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("ptracks")
    write_predict_tracks(make_study(3, seed=4, crossings=2), d)
    return d
