"""The FireFly-P accelerator in MyHDL (installed as ``fireflyp.hdl``)."""

from . import _fast_elaboration  # noqa: F401  (speeds up every elaboration; see the module)
