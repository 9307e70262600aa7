import json

import pytest

from fireflyp.config import HardwareConfig, NetworkConfig

pytestmark = pytest.mark.smoke  # part of `make smoke`


def test_defaults_and_round_trip():
    net = NetworkConfig(sizes=[28, 128, 8])
    assert net.neurons == ("lif", "linear") and net.plastic == (True, True)
    assert net.n_layers == 2 and net.layer_shape(1) == (8, 128) and net.synapses == 28 * 128 + 128 * 8
    d = net.to_dict()
    assert json.loads(json.dumps(d)) == d and d["sizes"] == [28, 128, 8]
    assert NetworkConfig.from_dict(d) == net
    assert NetworkConfig.from_json(net.to_json()) == net
    hw = HardwareConfig(lanes=8, clock_mhz=100)
    assert HardwareConfig.from_dict(hw.to_dict()) == hw


def test_json_file_round_trip(tmp_path):
    path = tmp_path / "net.json"
    net = NetworkConfig(sizes=[784, 1024, 10], w_max=4.0, plastic=[True, False])
    net.to_json(path)
    assert NetworkConfig.from_json(path) == net
    dense = NetworkConfig(sizes=[29, 128, 8], dense_input=True)
    assert NetworkConfig.from_json(dense.to_json()) == dense != NetworkConfig(sizes=[29, 128, 8])
    older = dense.to_dict()
    del older["dense_input"]  # a file from before the field: the sparse list it ran with
    assert NetworkConfig.from_dict(older).dense_input is False


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(sizes=[]), "sizes=.*needs an input width"),
        (dict(sizes=[4]), "sizes=.*needs an input width"),
        (dict(sizes=[4, 0]), r"sizes\[1\]=0: must be >= 1"),
        (dict(sizes=[4, 2.5]), r"sizes\[1\]=2.5: must be an integer"),
        (dict(sizes="4,2"), "sizes='4,2': must be a list"),
        (dict(sizes=[4, 2], neurons=["relu"]), r"neurons\[0\]='relu': unknown neuron kind"),
        (dict(sizes=[4, 2, 2], neurons=["lif"]), "neurons=.*one neuron kind per layer"),
        (dict(sizes=[4, 2], lam=float("nan")), "lam=nan: must be finite"),
        (dict(sizes=[4, 2], v_th=float("inf")), "v_th=inf: must be finite"),
        (
            dict(sizes=[4, 2], lam=0.9),
            "lam=0.9: is not exactly representable in float16; the nearest value is 0.89990234375",
        ),
        (dict(sizes=[4, 2], v_reset="0"), "v_reset='0': must be a number"),
        (dict(sizes=[4, 2], w_max=-1.0), "w_max=-1.0: must be > 0"),
        (dict(sizes=[4, 2], plastic=[True, True]), "plastic=.*one bool per layer"),
        (dict(sizes=[4, 2], plastic=[1]), r"plastic\[0\]=1: must be true or false"),
        (dict(sizes=[4, 2], dense_input="yes"), "dense_input='yes': must be true or false"),
    ],
)
def test_bad_network_config_names_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        NetworkConfig(**kwargs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(lanes=0), "lanes=0: must be >= 1"),
        (dict(lanes=True), "lanes=True: must be an integer"),
        (dict(clock_mhz=-5), "clock_mhz=-5: must be a positive"),
        (dict(clock_mhz=float("nan")), "clock_mhz=nan"),
        (dict(part="artix"), "part='artix': must be a Xilinx part name"),
        (dict(add_latency=0), "add_latency=0"),
    ],
)
def test_bad_hardware_config_names_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        HardwareConfig(**kwargs)


def test_from_dict_rejects_unknown_and_missing_fields():
    with pytest.raises(ValueError, match=r"unknown field\(s\) \['lanes'\]"):
        NetworkConfig.from_dict({"sizes": [2, 2], "lanes": 4})
    with pytest.raises(ValueError, match="sizes"):
        NetworkConfig.from_dict({"lam": 0.5})


def test_from_json_errors_name_the_file_and_line(tmp_path):
    bad = tmp_path / "hw.json"
    bad.write_text('{\n  "lanes": 16,\n  "clock_mhz": ,\n}\n')
    with pytest.raises(ValueError, match=rf"{bad}:3:\d+: not valid JSON"):
        HardwareConfig.from_json(bad)
    wrong = tmp_path / "net.json"
    wrong.write_text(json.dumps({"sizes": [3, 0]}))
    with pytest.raises(ValueError, match=rf"{wrong}: sizes\[1\]=0"):
        NetworkConfig.from_json(wrong)
    with pytest.raises(ValueError, match="missing.json: NetworkConfig file not found"):
        NetworkConfig.from_json(tmp_path / "missing.json")


def test_hardware_presets_by_name_json_or_default():
    from fireflyp.config import HARDWARE_PRESETS, board_hardware, hardware, two_stage_hardware

    assert hardware() == hardware("board") == board_hardware() == hardware("pipelined")
    board = board_hardware()
    assert (board.lanes, board.plasticity_pairs, board.add_latency, board.mul_latency) == (8, 2, 6, 7)
    assert (board.mem_latency, board.start_register) == (2, True)
    assert hardware("fast") == HardwareConfig() and hardware("fast").lanes == 16
    first = hardware("two_stage")
    assert first == two_stage_hardware() and (first.add_latency, first.mul_latency, first.mem_latency) == (2, 2, 1)
    assert hardware('{"lanes": 4}') == HardwareConfig(lanes=4)
    assert set(HARDWARE_PRESETS) == {"board", "fast", "pipelined", "two_stage"}
    with pytest.raises(ValueError, match="HardwareConfig file"):
        hardware("no_such_preset_or_file.json")
