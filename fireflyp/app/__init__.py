"""The application floor: what people run on top of the specification (``fireflyp.config``,
``golden``, ``cycles``), the hardware (``fireflyp.hdl``, ``cosim``, ``bitstream``) and the
workloads: the report that sets our figures beside the paper's (:mod:`.report`,
:mod:`.mnist_comparison`, the result files they read), the demos, the diagrams and the
tutorials' runner. ``fireflyp.cli`` is its front door. Nothing below imports from here
(docs/extending.md, "Which package may import which"; ``tests/test_layers.py``)."""
