import numpy as np
import pytest


@pytest.fixture(scope="session")
def anny_available():
    pytest.importorskip("anny", reason="the body tests need anny (pip install -e '.[test]')")
    return True


@pytest.fixture(scope="session")
def rest_body(anny_available):
    from lgnprep.body.anny_body import make_body

    return make_body()


@pytest.fixture(scope="session")
def making_body(anny_available):
    from lgnprep.body.anny_body import make_body
    from lgnprep.garments.synth import MAKING_POSE

    return make_body(pose=MAKING_POSE)


@pytest.fixture(scope="session")
def body_distance(making_body):
    from lgnprep.garments.synth import BodyDistance

    return BodyDistance(making_body, spacing=0.015)


@pytest.fixture(scope="session")
def synthesized(making_body, body_distance):
    """Every variant once, at a coarse grid, keyed by (category, variant)."""
    from lgnprep.categories import VARIANTS
    from lgnprep.garments.synth import sample_parameters, synthesize

    garments = {}
    for index, (category, variant) in enumerate(VARIANTS):
        params = sample_parameters(category, variant, np.random.default_rng(index))
        garments[category, variant] = (params, *synthesize(making_body, body_distance, params))
    return garments
