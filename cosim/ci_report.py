"""A co-simulation's outcome in the forms a CI reads: JSON and JUnit XML.

``fireflyp cosim --json out.json --junit out.xml`` writes both. Each timestep is one
test case: the steps before the first divergence passed, the diverging one failed
(its message is the divergence: quantity, layer, index, RTL and golden values with
their bits), the steps after it were not run (skipped). A CI dashboard then shows
which step of which configuration broke, without anyone writing Python.

``python -m fireflyp.cosim.ci_report build/junit/*.xml`` condenses JUnit files (pytest's
and these) into a Markdown summary, the tests, failures and skips of each file and
the failing cases by name, for a CI job's log and its step summary.
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from .accelerator_check import Comparison


def step_outcomes(result: Comparison) -> list[dict]:
    """``[{"step": t, "status": "passed" | "failed" | "skipped", "message": ...}]``."""
    failed_at = result.divergence.step if result.divergence is not None else None
    outcomes = []
    for t in range(result.steps):
        if failed_at is None or t < failed_at:
            outcomes.append({"step": t, "status": "passed"})
        elif t == failed_at:
            outcomes.append({"step": t, "status": "failed", "message": str(result.divergence)})
        else:
            outcomes.append({"step": t, "status": "skipped", "message": f"not run: timestep {failed_at} diverged"})
    return outcomes


def cosim_record(result: Comparison, *, net, hw, backend: str, inputs: str, seed: int) -> dict:
    """The JSON body of a co-simulation (``fireflyp.provenance.write_result`` adds provenance)."""
    divergence = result.divergence
    return {
        "passed": result.ok,
        "backend": backend,
        "net": net.to_dict(),
        "hw": hw.to_dict(),
        "inputs": inputs,
        "seed": seed,
        "steps": result.steps,
        "rtl_cycles": result.rtl_cycles,
        "model_cycles": result.model_cycles,
        "wall_s": result.wall_s,
        "first_divergence": None
        if divergence is None
        else {
            "step": divergence.step,
            "quantity": divergence.quantity,
            "layer": divergence.layer,
            "index": list(divergence.index),
            "text": str(divergence),
        },
        "per_step": step_outcomes(result),
    }


def write_junit(path: str | Path, record: dict) -> Path:
    """JUnit XML (the schema GitHub Actions, GitLab and Jenkins read): one suite, a case per timestep."""
    sizes = "-".join(map(str, record["net"]["sizes"]))
    name = f"fireflyp cosim {sizes} P={record['hw']['lanes']} on {record['backend']}"
    cases = record["per_step"]
    suite = ET.Element(
        "testsuite",
        name=name,
        tests=str(len(cases)),
        failures=str(sum(c["status"] == "failed" for c in cases)),
        skipped=str(sum(c["status"] == "skipped" for c in cases)),
        errors="0",
        time=f"{record['wall_s']:.3f}",
    )
    for case in cases:
        element = ET.SubElement(
            suite, "testcase", classname=f"cosim.{record['backend']}.{sizes}", name=f"timestep {case['step']}"
        )
        if case["status"] == "failed":
            ET.SubElement(element, "failure", message=case["message"], type="divergence").text = case["message"]
        elif case["status"] == "skipped":
            ET.SubElement(element, "skipped", message=case["message"])
    cycles = ET.SubElement(suite, "system-out")
    cycles.text = f"device cycles {record['rtl_cycles']}, cycle model {record['model_cycles']}"
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    root = ET.Element("testsuites", name="fireflyp", tests=suite.get("tests", "0"), failures=suite.get("failures", "0"))
    root.append(suite)
    tree = ET.ElementTree(root)
    ET.indent(tree)
    tree.write(path, encoding="utf-8", xml_declaration=True)
    return path


def junit_summary(paths) -> str:
    """A Markdown summary of JUnit XML files: one table row per file (tests, failures,
    errors, skipped), then each failing or erroring case with the first line of its
    message. A file that is missing or not JUnit XML raises ``ValueError`` naming it."""
    rows, failing = [], []
    for path in map(Path, paths):
        try:
            root = ET.parse(path).getroot()
        except (OSError, ET.ParseError) as err:
            raise ValueError(f"{path}: not a readable JUnit XML file ({err})") from None
        suites = [root] if root.tag == "testsuite" else root.findall("testsuite")
        if root.tag not in ("testsuite", "testsuites"):
            raise ValueError(f"{path}: not JUnit XML (root element <{root.tag}>)")
        counts = {
            key: sum(int(suite.get(key, 0)) for suite in suites) for key in ("tests", "failures", "errors", "skipped")
        }
        rows.append(
            f"| {path.name} | {counts['tests']} | {counts['failures']} | {counts['errors']} | {counts['skipped']} |"
        )
        for case in (case for suite in suites for case in suite.iter("testcase")):
            for kind in ("failure", "error"):
                found = case.find(kind)
                if found is not None:
                    first = (found.get("message") or found.text or "").strip().splitlines()
                    where = ".".join(filter(None, (case.get("classname"), case.get("name"))))
                    failing.append(f"- **{kind}** `{where}`: {first[0] if first else '(no message)'}")
    lines = ["| file | tests | failures | errors | skipped |", "|---|---|---|---|---|", *rows]
    if failing:
        lines += ["", "Failing cases:", *failing]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    try:
        print(junit_summary(sys.argv[1:]), end="")
    except ValueError as err:
        print(f"ci_report: {err}", file=sys.stderr)
        sys.exit(2)
