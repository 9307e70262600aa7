"""The board default by component, from a hierarchical synthesis (Yosys
``synth_xilinx -family xc7`` with the hierarchy kept): each module the converted top
instantiates (``fireflyp convert accelerator`` without ``--flat``), and their sums in
the paper's Table I rows, forward (the psum unit and the neuron units), update (the
plasticity engine) and others (memories, scheduler, host port and the top's glue).

    python benchmarks/components.py [--json docs/results/components.json]

``fireflyp report`` sets the rows beside Table I. Yosys optimises inside each
module only, so the hierarchical total can exceed the flat synthesis's
(``make bench-resources``); the JSON holds both the per-module figures and the total.
"""

from __future__ import annotations

import argparse

from resources import figures

from fireflyp.bitstream.yosys import estimate_components
from fireflyp.config import ant_net, board_hardware
from fireflyp.hdl.accelerator import AcceleratorGeometry, accelerator_design
from fireflyp.hdl.hierarchy import GROUPS
from fireflyp.provenance import write_result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args()
    board = board_hardware()
    design = accelerator_design(AcceleratorGeometry.from_configs(ant_net(), board))
    estimate = estimate_components(design)
    print(f"{design.name}: {estimate.source}, hierarchy kept ({estimate.seconds:.0f} s)")
    print(estimate.table())
    result = {
        "design": design.name,
        "yosys": estimate.source,
        "board_default": board.to_dict(),
        "net": ant_net().sizes,
        "modules": [
            {"module": m.name, "component": m.function, "label": m.label, "group": m.group, "instances": m.instances}
            | {"resources": figures(m.own)}
            for m in estimate.modules
        ],
        "top_own_logic": figures(estimate.top),
        "groups": {g: figures(estimate.group(g)) for g in GROUPS},
        "total": figures(estimate.total),
        "synthesis_s": estimate.seconds,
    }
    if args.json:
        write_result(args.json, result)


if __name__ == "__main__":
    main()
