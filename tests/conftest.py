"""Shared pytest fixtures."""
import pytest


@pytest.fixture(params=["scalar_rgb", "llvm_ad_rgb"])
def variant(request):
    """Each test in scalar_rgb and in llvm_ad_rgb (a failure, not a skip, when
    Dr.Jit's LLVM backend cannot be initialised). Modules may define their own."""
    import raycga  # noqa: F401
    import drjit as dr
    import mitsuba as mi

    if request.param not in mi.variants():
        pytest.fail(f"{request.param} is not compiled into this Mitsuba")
    if request.param.startswith("llvm") and not dr.has_backend(dr.JitBackend.LLVM):
        pytest.fail("Dr.Jit's LLVM backend could not be initialised")
    mi.set_variant(request.param)
    return request.param
