import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODELS = os.path.join(ROOT, "models")


def model(*parts):
    """Absolute path of a file under models/."""
    return os.path.join(MODELS, *parts)


@pytest.fixture(scope="session")
def paper_report(tmp_path_factory):
    """(folder, index.html) of the paper report, built once per test session
    (the report tests and the installed-wheel test share it)."""
    from rinscov.report import paper
    d = tmp_path_factory.mktemp("paper")
    html = paper.build("paper", out_dir=str(d), use_cache=True, progress=False)
    return str(d), html


@pytest.fixture
def rng():
    import numpy as np
    return np.random.default_rng(20261214)
