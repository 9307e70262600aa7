"""The tutorials' prose checker can fail: a claimed print or expected-output line that the
block does not print stops the run, naming the block and the claim."""

import pytest

from fireflyp.app import tutorials

PAGE = """# A page

```python
print("x =", 3, "and y =", 0.125)
```

It prints `x = 3 and y = 0.125`: the two numbers.

```python
for n in range(3):
    print("line", n)
```

Expected output:

```
line 0
line … 2
```

prints `nothing`: a later paragraph's words are not a claim about the block.
"""


def test_true_claims_pass_and_a_changed_number_fails(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(PAGE)
    assert tutorials.claims(page) == [["x = 3 and y = 0.125"], ["line 0", "line … 2"]]
    tutorials.run(page)
    page.write_text(PAGE.replace("y = 0.125`", "y = 0.25`"))
    with pytest.raises(AssertionError, match=r"page.md, block 1: the prose says it prints `x = 3 and y = 0.25`"):
        tutorials.run(page)
    page.write_text(PAGE.replace("line 0\n", "line 7\n"))
    with pytest.raises(AssertionError, match=r"block 2: the prose says it prints `line 7`"):
        tutorials.run(page)
