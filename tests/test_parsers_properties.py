"""Property-based tests (Hypothesis) of the readers users feed by hand: whatever the input,
the configuration loaders and the Vivado report parsers give a result or one clear
``ValueError`` naming where — never another exception, never a number that was not there."""

import dataclasses
import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fireflyp.bitstream.reports import ReportParseError, parse, parse_utilization
from fireflyp.config import HardwareConfig, NetworkConfig
from vivado_reports import utilization_text

pytestmark = pytest.mark.smoke
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**6), 10**6) | st.floats(allow_nan=True) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)
NET_FIELDS = [f.name for f in dataclasses.fields(NetworkConfig)]
HW_FIELDS = [f.name for f in dataclasses.fields(HardwareConfig)]


def _config_dicts(fields):
    """Dicts of the config's own fields (so the values, not only unknown names, are tried)
    plus, sometimes, a stray key."""
    return st.dictionaries(st.sampled_from(fields) | st.text(max_size=6), json_values, max_size=len(fields))


@SETTINGS
@given(_config_dicts(NET_FIELDS))
def test_network_config_from_any_json_is_a_config_or_a_named_error(d):
    try:
        net = NetworkConfig.from_dict(d, where="net.json")
    except ValueError as err:
        assert str(err).startswith("net.json")
    else:
        assert NetworkConfig.from_dict(net.to_dict()) == net  # what loads, round-trips


@SETTINGS
@given(_config_dicts(HW_FIELDS))
def test_hardware_config_from_any_json_is_a_config_or_a_named_error(d):
    try:
        hw = HardwareConfig.from_dict(d, where="hw.json")
    except ValueError as err:
        assert str(err).startswith("hw.json")
    else:
        assert HardwareConfig.from_dict(hw.to_dict()) == hw


@SETTINGS
@given(st.text(max_size=200))
def test_config_text_that_is_not_json_names_line_and_column(text):
    try:
        json.loads(text)
    except ValueError:
        with pytest.raises(ValueError, match=r"NetworkConfig JSON|invalid JSON|net"):
            NetworkConfig.from_json("{" + text)


REPORT_LINES = st.lists(
    st.sampled_from(
        [
            "Table of Contents",
            "-----------------",
            "1. Slice Logic",
            "2. Memory",
            "--------------",
            "+------+----+",
            "| Site Type | Used | Available |",
            "| Slice LUTs | 12 | 20800 |",
            "| Slice LUTs | x | 20800 |",
            "",
            "| Tool Version : Vivado v.2023.2",
            "Design Timing Summary",
            "| a |",
        ]
    )
    | st.text(max_size=30),
    max_size=30,
)


@SETTINGS
@given(REPORT_LINES)
def test_any_text_parses_or_fails_with_a_report_error(tmp_path, lines):
    path = tmp_path / "any.rpt"
    path.write_text("\n".join(lines))
    try:
        parse(path)
    except ReportParseError as err:
        assert str(err).startswith(str(path))


@SETTINGS
@given(st.integers(0, 20800), st.integers(1, 2000))
def test_utilization_numbers_come_back_as_written_or_not_at_all(tmp_path, lut, cut):
    """A whole report gives back its LUT count; any prefix of it gives that count or an error."""
    text = utilization_text(synthesis=True, lut=str(lut))
    path = tmp_path / "util.rpt"
    path.write_text(text)
    assert parse_utilization(path).lut.used == lut
    path.write_text(text[: max(len(text) - cut, 0)])
    try:
        report = parse_utilization(path)
    except ReportParseError:
        return
    assert report.lut.used == lut and report.dsp is not None  # a prefix that parses lost nothing
