"""The FireFly-P accelerator in MyHDL (``fireflyp.hdl``)."""
