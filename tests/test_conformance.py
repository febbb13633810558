"""Every built-in backend runs the backend conformance suite."""

import pytest

from mmb_lite.testing.conformance import *  # noqa: F401,F403

pytest.importorskip("pymunk")


@pytest.fixture(params=["planar", "dart"])
def backend_name(request):
    if request.param == "dart":
        pytest.importorskip("dartpy")
    return request.param
