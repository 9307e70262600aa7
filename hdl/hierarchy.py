"""Hierarchical Verilog: the accelerator's components as Verilog modules of their own.

MyHDL's converter flattens a design into one module, which is what the
co-simulations run; a synthesis tool then has no hierarchy to report by, so
Vivado's ``report_utilization -hierarchical`` and Yosys's per-module ``stat``
cannot split the resources the way the paper's Table I does (forward engine,
update engine, the rest). :func:`convert_hierarchical` writes the same hardware as a
top that instantiates its components:

1. the top is elaborated once with every :func:`component` call recorded (the
   block function, its elaboration constants and the widths and initial values of
   the signals it is given, interfaces and lists of signals taken apart field by
   field);
2. each distinct component is converted on its own, as a top whose ports are
   those signals (``<argument>`` for a signal, ``<argument>_<field>`` for an
   interface's field, ``<argument>_<k>`` for a list's element), and the converter's
   own analysis says which of them it drives;
3. the top is converted again with each component replaced by an instance of its
   module: the converter's user-defined-code hook, with the ports a component
   drives declared as wires it does not drive itself.

The modules are the same MyHDL code converted with the same options, so the
hierarchy changes no logic; ``tests/test_hierarchy.py`` replays the flat top's
golden-checked vectors (the travelling testbench) on the hierarchical top of a small
net and, in the slow tier, of the board default.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.util
import inspect
import re
from pathlib import Path
from typing import Callable

from myhdl import Signal, intbv
from myhdl._block import _Block, _uniqueify_name, block_decorator
from myhdl._extractHierarchy import _UserVerilogCode
from myhdl._ShadowSignal import _ShadowSignal
from myhdl._Signal import _Signal
from myhdl.conversion._toVerilog import _intRepr

from .design import Design, convert
from .ports import _Interface

GROUPS = ("forward", "update", "others")
"""The paper's Table I rows; every component belongs to one."""

COMPONENTS: dict[str, str] = {}
"""Every component's function name -> its group (filled as the ``hdl`` modules load)."""


@dataclasses.dataclass(frozen=True)
class Module:
    """One component converted on its own: its module name, its component's name and
    what the top calls its (first) instance (``ram_weights_0``; the component's name
    where it has no naming rule), the Table I group it counts in, and its ports in
    order, each ``(name, width, direction)``."""

    name: str
    function: str
    label: str
    group: str
    ports: tuple[tuple[str, int, str], ...]
    verilog: str


@dataclasses.dataclass
class _Call:
    """A component call seen while the top was elaborated."""

    function: "_Component"  # the decorated block function (its ``group`` is the call's)
    label: str  # the instance's name where the component names its instances, else the function's
    arguments: dict  # the bound arguments, as given
    signals: dict  # port name -> the top's signal
    key: str  # what determines the module's Verilog: the function and its constants


_collecting: list | None = None  # pass 1: the calls seen
_depth = 0  # pass 1: how many component calls are being elaborated (only the outermost count)
_modules: dict | None = None  # pass 3: key -> Module


class _Component(block_decorator):
    """A ``@block`` decorator that records or replaces its calls in hierarchical
    conversion. MyHDL reads a block's call context from fixed stack depths (the
    block function's frame three above its own), so a call is handled here in
    ``__call__`` itself, as ``block_decorator.__call__`` does, never one frame deeper."""

    group: str
    instance_name: Callable[[dict], str] | None

    def __call__(self, *args, **kwargs):
        global _depth
        name = _uniqueify_name(self.func.__name__ + str(self.calls))
        self.calls += 1
        if _modules is not None or (_collecting is not None and _depth == 0):
            arguments = self._arguments(args, kwargs)
            signals, constants = _take_apart(arguments)
            key = _key(self.func, constants, signals)
        if _modules is not None:
            instance = self.instance_name(arguments) if self.instance_name else name
            shell = _Block(_no_logic, _ShellDecorator, name, self.srcfile, self.srcline, False)
            _wire(shell, _modules[key], signals, instance)
            return shell
        if _collecting is not None and _depth == 0:
            label = self.instance_name(arguments) if self.instance_name else self.func.__name__
            _collecting.append(_Call(self, label, arguments, signals, key))
        _depth += _collecting is not None
        try:
            return _Block(self.func, self, name, self.srcfile, self.srcline, False, *args, **kwargs)
        finally:
            _depth -= _collecting is not None

    def _arguments(self, args, kwargs) -> dict:
        bound = inspect.signature(self.func).bind(*args, **kwargs)
        bound.apply_defaults()
        return dict(bound.arguments)


def component(group: str, instance_name: Callable[[dict], str] | None = None):
    """``@block`` for a component of its own in hierarchical conversion, counted in
    Table I's ``group``; outside :func:`convert_hierarchical` it is ``@block``.
    ``instance_name(arguments)``: the Verilog instance's name (default: MyHDL's block
    name, ``<function><k>``)."""
    if group not in GROUPS:
        raise ValueError(f"group={group!r}: Table I's groups are {GROUPS}")

    def wrap(function) -> _Component:
        COMPONENTS[function.__name__] = group
        decorator = _Component(function)
        decorator.group, decorator.instance_name = group, instance_name
        return decorator

    return wrap


def _key(function, constants: dict, signals: dict) -> str:
    """What determines a component's Verilog: its function, constants and port shapes."""
    shapes = tuple((n, len(s), s._min, s._max, int(s._init)) for n, s in signals.items())
    return f"{function.__module__}.{function.__name__}{constants!r}{shapes}"


def _take_apart(arguments: dict) -> tuple[dict, dict]:
    """(port name -> signal, argument -> constant) of a component call."""
    signals: dict = {}
    constants = {}
    for name, value in arguments.items():
        if isinstance(value, _Interface):
            for field in value.FIELDS:
                _add_ports(signals, f"{name}_{field}", getattr(value, field))
        elif isinstance(value, _Signal) or _is_signal_list(value):
            _add_ports(signals, name, value)
        else:
            constants[name] = value
    seen: dict[int, str] = {}
    for name, signal in signals.items():
        if id(signal) in seen:
            raise ValueError(
                f"one signal given as both {seen[id(signal)]} and {name}: a separately converted "
                "component needs one signal per port"
            )
        seen[id(signal)] = name
    return signals, constants


def _add_ports(signals: dict, name: str, value) -> None:
    """A signal is the port ``name``; a list of signals the ports ``name_0``, ``name_1``, ..."""
    if isinstance(value, _Signal):
        signals[name] = value
    elif _is_signal_list(value):
        for k, v in enumerate(value):
            signals[f"{name}_{k}"] = v
    else:
        raise TypeError(f"{name}: a component's port must be a signal or a list of signals, not {type(value).__name__}")


def _ports_of(ports: dict, name: str, like):
    """The value :func:`_add_ports` took apart as ``name``, rebuilt from ``ports``."""
    if isinstance(like, _Signal):
        return ports[name]
    return [ports[f"{name}_{k}"] for k in range(len(like))]


def _fresh(signal) -> Signal:
    """A plain signal of ``signal``'s type, range and initial value: a port of the
    separately converted module (an output's initial value is its register's)."""
    if isinstance(signal._init, bool):
        return Signal(bool(signal._init))
    return Signal(intbv(int(signal._init), min=signal._min, max=signal._max))


def _rebuild(call: _Call, ports: dict) -> dict:
    """The call's arguments with its signals replaced by ``ports`` (name -> signal)."""
    arguments = {}
    for name, value in call.arguments.items():
        if isinstance(value, _Interface):
            fields = {f: _ports_of(ports, f"{name}_{f}", getattr(value, f)) for f in value.FIELDS}
            arguments[name] = type(value).of(**fields)
        elif isinstance(value, _Signal) or _is_signal_list(value):
            arguments[name] = _ports_of(ports, name, value)
        else:
            arguments[name] = value
    return arguments


# MyHDL names a top's ports after its function's arguments, read from the source, so
# each component's top is a function written for the purpose, one argument per port;
# it calls the component from its own body (the call context MyHDL expects)
_STANDALONE = '''"""Written by fireflyp.hdl.hierarchy: {function} as a top of its own."""
from myhdl import block

from fireflyp.hdl import hierarchy


@block
def {name}({ports}):
    function, arguments = hierarchy._standalone_call({name!r}, locals())
    return function(**arguments)
'''

_standalone: dict[str, _Call] = {}


def _standalone_call(name: str, ports: dict):
    call = _standalone[name]
    return call.function, _rebuild(call, ports)


def _convert_standalone(call: _Call, name: str, out_dir: Path) -> Module:
    """``call``'s component converted as the top ``name`` (``<out_dir>/<name>.v``)."""
    source = out_dir / f"_{name}_top.py"
    source.write_text(
        _STANDALONE.format(function=call.function.func.__name__, name=name, ports=", ".join(call.signals))
    )
    spec = importlib.util.spec_from_file_location(f"_fireflyp_hierarchy_{name}", source)
    assert spec is not None and spec.loader is not None
    generated = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(generated)
    _standalone[name] = call
    fresh = {port: _fresh(signal) for port, signal in call.signals.items()}
    try:
        top = getattr(generated, name)
        path = convert(Design(name, lambda: top(**fresh), ()), out_dir)
    finally:
        del _standalone[name]
        source.unlink()
    text = path.read_text()
    path.unlink()
    outputs = set(_OUTPUT.findall(text))
    text = _initialised_outputs(text, {port: fresh[port] for port in outputs})
    ports = tuple((port, len(s), "out" if port in outputs else "in") for port, s in fresh.items())
    return Module(name, call.function.func.__name__, call.label, call.function.group, ports, text)


_OUTPUT = re.compile(r"^output (?:\[[^\]]*\] )?(\w+);$", re.MULTILINE)


def _initialised_outputs(verilog: str, outputs: dict) -> str:
    """MyHDL writes a top's output registers without the initial value
    (``initial_values=True`` gives one to every other register); in the flat top the
    same register has it, so give it here too (the FPGA's configuration loads it, and a
    simulation starts from it, not from x)."""

    def initialise(m):
        signal = outputs[m.group(2)]
        return f"{m.group(1)}{m.group(2)} = {_intRepr(int(signal._init))};"

    if not outputs:
        return verilog
    names = "|".join(re.escape(n) for n in outputs)
    return re.sub(rf"^(reg (?:signed )?(?:\[[^\]]*\] )?)({names});$", initialise, verilog, flags=re.MULTILINE)


def _wire(shell: _Block, module: Module, signals: dict, instance: str) -> None:
    """Make ``shell`` (a block with no logic) convert as an instance of ``module``
    connected to the top's ``signals``: the ports the module drives are wires the top
    does not drive, the others are read."""
    for (_, _, direction), signal in zip(module.ports, signals.values()):
        if direction == "out":
            signal.driven = "wire"
        else:
            signal.read = True
            if isinstance(signal, _ShadowSignal):  # its assign is written where a reader is seen
                signal._driven = "wire"
        signal._markUsed()
    shell.sigdict = dict(signals)  # names the signals no generator of the top mentions
    connections = ",\n".join(f"    .{port}(${port})" for port in signals)
    text = f"{module.name} {instance} (\n{connections}\n);"
    shell.verilog_code = _UserVerilogCode(text, dict(signals), module.name, _no_logic, __file__, 0)


def _is_signal_list(value) -> bool:
    return isinstance(value, (list, tuple)) and bool(value) and all(isinstance(v, _Signal) for v in value)


def _no_logic():
    return []


class _ShellDecorator:  # a shell's _Block asks its decorator for user code; it has none
    calls = 0


@contextlib.contextmanager
def _state(collecting=None, modules=None):
    global _collecting, _modules
    outer = _collecting, _modules
    _collecting, _modules = collecting, modules
    try:
        yield
    finally:
        _collecting, _modules = outer


def convert_hierarchical(design: Design, out_dir: str | Path) -> tuple[Path, list[Module]]:
    """Write ``<out_dir>/<design.name>.v``: the top, instantiating its components,
    then one module per distinct component (a synthesis tool, a simulator and
    Vivado's project read them from the one file, as they read the flat top). Return
    the path and the modules, in the order the top first instantiates them."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    calls: list[_Call] = []
    with _state(collecting=calls):
        design.factory(**design.signals())
    distinct: dict[str, _Call] = {}
    for call in calls:
        distinct.setdefault(call.key, call)
    per_function: dict[str, list[str]] = {}
    for key, call in distinct.items():
        per_function.setdefault(call.function.__name__, []).append(key)
    modules: dict[str, Module] = {}
    for function, keys in per_function.items():
        for k, key in enumerate(keys):
            name = f"{design.name}_{function}" + (f"_{k}" if len(keys) > 1 else "")
            modules[key] = _convert_standalone(distinct[key], name, out_dir)
    with _state(modules=modules):
        top = convert(design, out_dir)
    top.write_text(top.read_text() + "".join(f"\n{m.verilog}" for m in modules.values()))
    return top, list(modules.values())


def group_of_module(module: str) -> str | None:
    """The Table I group of a module :func:`convert_hierarchical` wrote
    (``<top>_<component>`` or ``<top>_<component>_<k>``; a tool's report may drop the
    prefix), by its component's name; None for any other module."""
    from . import accelerator  # noqa: F401  (its modules' components register as they load)

    for function in sorted(COMPONENTS, key=len, reverse=True):  # psum_unit before unit, say
        if re.search(rf"(?:^|_){re.escape(function)}(?:_\d+)?$", module):
            return COMPONENTS[function]
    return None
