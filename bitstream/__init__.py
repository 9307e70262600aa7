"""Vivado flow for the Cmod A7-35T and its report parsers (``fireflyp.bitstream``)."""
