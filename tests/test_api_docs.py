"""The API reference builds from the docstrings (``make docs``): every module of the
package imports under pdoc and gets its page, with no warning (a module left out, a
broken reference)."""

from fireflyp.app import api_docs


def test_the_api_reference_builds_with_every_module(tmp_path):
    index, problems = api_docs.build(tmp_path / "api")
    assert problems == [], "\n".join(problems)
    assert index.is_file()
    pages = {p.relative_to(tmp_path / "api").as_posix() for p in (tmp_path / "api").rglob("*.html")}
    for module in (
        "fireflyp/config.html",
        "fireflyp/golden.html",
        "fireflyp/cycles.html",
        "fireflyp/hdl/accelerator.html",
        "fireflyp/cosim/lockstep.html",
        "fireflyp/workloads/mnist/evaluate.html",
        "fireflyp/bitstream/timing.html",
    ):
        assert module in pages, module
    assert "check_array" in (tmp_path / "api" / "fireflyp" / "golden.html").read_text()
