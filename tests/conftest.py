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
    from lgnprep.garments.build import synthesize_garment

    garments = {}
    for index, (category, variant) in enumerate(VARIANTS):
        params, vertices, faces, _ = synthesize_garment(making_body, body_distance, category, variant, index,
                                                        f"{category}_{variant}")
        garments[category, variant] = (params, vertices, faces)
    return garments
