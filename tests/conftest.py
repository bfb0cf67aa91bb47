import numpy as np
import pytest


@pytest.fixture(scope="session")
def world():
    from agplan.world.worldgen import paper_world
    return paper_world()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
