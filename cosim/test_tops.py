"""Test tops: the psum unit and the neuron unit with their memories, loadable from
flat ports, so the lock-step checks (:mod:`.psum_check`, :mod:`.neuron_check`) drive
each unit alone on every backend; the scheduler, the host port and the plasticity
engine with flat ports (a converted top cannot take an interface), for their MyHDL
benches on the converted Verilog (``tests/test_scheduler.py``,
``tests/test_host_port.py``, ``tests/test_plasticity_engine.py``). They are test fixtures, not part of the
accelerator, so they live here rather than beside the units in ``hdl/``."""

from __future__ import annotations

from myhdl import ConcatSignal, Signal, always, always_comb, block, concat, intbv

from fireflyp.hdl.memory import address_bits, sdp_ram
from fireflyp.hdl.host_port import host_port
from fireflyp.hdl.neuron import NeuronGeometry, neuron_unit
from fireflyp.hdl.plasticity import PlasticityGeometry, plasticity_unit
from fireflyp.hdl.ports import ConfigWrite, EngineControl, HostMemory, RamPort, ReadPort, RunControl, Stream, WritePort
from fireflyp.hdl.psum import PsumGeometry, psum_unit
from fireflyp.hdl.scheduler import scheduler


@block
def psum_test_top(
    clk, host_we, host_sel, host_addr, host_data, n_events, start, res_raddr, res_rdata, done, geo: PsumGeometry
):
    """The psum unit with its three memories, loadable from flat ports, for testing
    on every backend: ``host_sel`` 0 writes weight word ``host_addr``, 1 writes
    event ``host_addr`` (``{j, a}`` in ``host_data``); results are read back
    through ``res_raddr``/``res_rdata`` one cycle later."""
    width = 16 * geo.lanes
    w_we, e_we = Signal(bool(0)), Signal(bool(0))
    layer, current = Signal(intbv(0)[4:]), Signal(intbv(0)[4:])  # one layer: always 0
    w_waddr = Signal(intbv(0)[address_bits(geo.weight_depth) :])
    w_raddr = Signal(intbv(0)[geo.row_bits :])
    w_wdata, w_rdata = Signal(intbv(0)[width:]), Signal(intbv(0)[width:])
    ev_waddr, ev_raddr = Signal(intbv(0)[geo.event_bits :]), Signal(intbv(0)[geo.event_bits :])
    ev_wdata, ev_rdata = Signal(intbv(0)[geo.event_bits + 16 :]), Signal(intbv(0)[geo.event_bits + 16 :])
    r_we = Signal(bool(0))
    r_waddr = Signal(intbv(0)[address_bits(geo.tiles) :])
    r_wdata = Signal(intbv(0)[width:])

    w_ra = Signal(intbv(0)[address_bits(geo.weight_depth) :])

    @always_comb
    def weight_address():
        w_ra.next = w_raddr[len(w_ra) :]

    @always_comb
    def host_writes():
        w_we.next = host_we and not host_sel
        e_we.next = host_we and host_sel
        w_waddr.next = host_addr[len(w_waddr) :]
        ev_waddr.next = host_addr[len(ev_waddr) :]
        w_wdata.next = host_data[width:]
        ev_wdata.next = host_data[len(ev_wdata) :]

    return (
        host_writes,
        weight_address,
        sdp_ram(clk, w_we, w_waddr, w_wdata, w_ra, w_rdata, geo.weight_depth, latency=geo.mem_latency),
        sdp_ram(clk, e_we, ev_waddr, ev_wdata, ev_raddr, ev_rdata, geo.n_in, latency=geo.mem_latency),
        sdp_ram(clk, r_we, r_waddr, r_wdata, res_raddr, res_rdata, geo.tiles),
        psum_unit(
            clk,
            start,
            layer,
            current,
            n_events,
            ReadPort.of(raddr=ev_raddr, rdata=ev_rdata),
            ReadPort.of(raddr=w_raddr, rdata=w_rdata),
            WritePort.of(we=r_we, waddr=r_waddr, wdata=r_wdata),
            done,
            geo,
        ),
    )


@block
def neuron_test_top(
    clk,
    host_we,
    host_sel,
    host_addr,
    host_data,
    lam,
    v_th,
    v_reset,
    start,
    read_sel,
    read_addr,
    read_data,
    done,
    n_events,
    geo: NeuronGeometry,
):
    """The unit with its memories (those it reads at ``geo.mem_latency``), loadable from
    flat ports for testing: ``host_sel`` 0 writes psum word ``host_addr``, 1 writes V, 2
    writes the old trace; ``read_sel`` 0 reads V, 1 the new trace, 2 an event ``{i, a}``,
    3 an activation (one cycle later)."""
    N, W = geo.n_out, 16 * geo.lanes
    nb, tbits = geo.neuron_bits, address_bits(geo.tiles)
    sig = lambda bits: Signal(intbv(0)[bits:]) if bits > 1 else Signal(bool(0))  # noqa: E731
    p_we, so_we = sig(1), sig(1)
    p_waddr, p_raddr, p_rdata = sig(tbits), sig(tbits), sig(W)
    v_raddr, v_rdata, v_we, v_waddr, v_wdata = sig(nb), sig(16), sig(1), sig(nb), sig(16)
    v_mem_we, v_mem_waddr, v_mem_wdata, v_mem_raddr = sig(1), sig(nb), sig(16), sig(nb)
    so_raddr, so_rdata = sig(nb), sig(16)
    s_we, s_waddr, s_wdata, sn_raddr, sn_rdata = sig(1), sig(nb), sig(16), sig(nb), sig(16)
    ev_we, ev_waddr, ev_wdata, ev_raddr, ev_rdata = sig(1), sig(nb), sig(nb + 16), sig(nb), sig(nb + 16)
    act_we, act_waddr, act_wdata, act_raddr, act_rdata = sig(1), sig(nb), sig(16), sig(nb), sig(16)
    v_out = sig(16)
    sel_q = sig(2)

    @always_comb
    def host():
        p_we.next = host_we and host_sel == 0
        so_we.next = host_we and host_sel == 2
        p_waddr.next = host_addr[tbits:]
        # the V memory is shared by the host (load) and the unit (update)
        if host_we and host_sel == 1:
            v_mem_we.next = 1
            v_mem_waddr.next = host_addr[nb:]
            v_mem_wdata.next = host_data[16:]
        else:
            v_mem_we.next = v_we
            v_mem_waddr.next = v_waddr
            v_mem_wdata.next = v_wdata
        v_mem_raddr.next = v_raddr
        sn_raddr.next = read_addr[nb:]
        ev_raddr.next = read_addr[nb:]
        act_raddr.next = read_addr[nb:]

    @always(clk.posedge)
    def remember_sel():
        sel_q.next = read_sel

    @always_comb
    def read_mux():
        if sel_q == 0:
            read_data.next = concat(intbv(0)[nb:], v_out)
        elif sel_q == 1:
            read_data.next = concat(intbv(0)[nb:], sn_rdata)
        elif sel_q == 2:
            read_data.next = ev_rdata
        else:
            read_data.next = concat(intbv(0)[nb:], act_rdata)

    # a second read port on V for the host: a copy written alongside
    v_copy_raddr = sig(nb)

    @always_comb
    def v_host_read():
        v_copy_raddr.next = read_addr[nb:]

    so_waddr, so_wdata = sig(nb), sig(16)

    @always_comb
    def old_trace_load():
        so_waddr.next = host_addr[nb:]
        so_wdata.next = host_data[16:]

    p_wdata = sig(W)

    @always_comb
    def psum_load():
        p_wdata.next = host_data[W:]

    return (
        host,
        remember_sel,
        read_mux,
        v_host_read,
        old_trace_load,
        psum_load,
        sdp_ram(clk, p_we, p_waddr, p_wdata, p_raddr, p_rdata, geo.tiles, latency=geo.mem_latency),
        sdp_ram(clk, v_mem_we, v_mem_waddr, v_mem_wdata, v_mem_raddr, v_rdata, N, latency=geo.mem_latency),
        sdp_ram(clk, v_mem_we, v_mem_waddr, v_mem_wdata, v_copy_raddr, v_out, N),
        sdp_ram(clk, so_we, so_waddr, so_wdata, so_raddr, so_rdata, N, latency=geo.mem_latency),
        sdp_ram(clk, s_we, s_waddr, s_wdata, sn_raddr, sn_rdata, N),
        sdp_ram(clk, ev_we, ev_waddr, ev_wdata, ev_raddr, ev_rdata, N),
        sdp_ram(clk, act_we, act_waddr, act_wdata, act_raddr, act_rdata, N),
        neuron_unit(
            clk,
            start,
            done,
            lam,
            v_th,
            v_reset,
            ReadPort.of(raddr=p_raddr, rdata=p_rdata),
            RamPort.of(raddr=v_raddr, rdata=v_rdata, we=v_we, waddr=v_waddr, wdata=v_wdata),
            # the old traces are read from one memory, the new written to another
            RamPort.of(raddr=so_raddr, rdata=so_rdata, we=s_we, waddr=s_waddr, wdata=s_wdata),
            WritePort.of(we=ev_we, waddr=ev_waddr, wdata=ev_wdata),
            WritePort.of(we=act_we, waddr=act_waddr, wdata=act_wdata),
            n_events,
            geo,
        ),
    )


@block
def scheduler_test_top(
    clk,
    reset_req,
    run_req,
    drain_req,
    run_steps,
    fwd_done,
    upd_done,
    upd_en,
    input_start,
    psum_starts,
    upd_starts,
    done,
    busy,
    pending,
    par,
    first,
    fresh,
    fresh_soon,
    cycles,
    layers: int,
):
    """The scheduler with its per-layer start lines as 16-bit vectors (bit l: layer
    l), so that it converts alone (a list of signals cannot be a port): the other
    ports are the scheduler's own."""
    engines = EngineControl.of(
        input_start=input_start,
        psum_start=[Signal(bool(0)) for _ in range(layers)],
        upd_start=[Signal(bool(0)) for _ in range(layers)],
        fwd_done=fwd_done,
        upd_done=upd_done,
    )
    ctl = RunControl.of(
        reset_req=reset_req,
        run_req=run_req,
        drain_req=drain_req,
        run_steps=run_steps,
        done=done,
        busy=busy,
        pending=pending,
        cycles=cycles,
    )
    core = scheduler(clk, ctl, engines, upd_en, par, first, fresh, fresh_soon, layers)
    padding = 16 - layers
    psum_bits = ConcatSignal(intbv(0)[padding:], *reversed(engines.psum_start))
    upd_bits = ConcatSignal(intbv(0)[padding:], *reversed(engines.upd_start))

    @always_comb
    def flatten():
        psum_starts.next = psum_bits
        upd_starts.next = upd_bits

    return core, flatten


@block
def host_port_test_top(
    clk,
    cmd_valid,
    cmd_ready,
    cmd_data,
    rsp_valid,
    rsp_ready,
    rsp_data,
    h_we,
    h_wkind,
    h_layer,
    h_waddr,
    h_wdata,
    h_reading,
    h_rkind,
    h_raddr,
    h_rdata,
    cfg_we,
    cfg_reg,
    cfg_val,
    reset_req,
    run_req,
    drain_req,
    run_steps,
    sched_done,
    sched_busy,
    pending,
    cycles,
    lanes: int,
    coeff_beats: int = 1,
):
    """:func:`~fireflyp.hdl.host_port.host_port` with every interface's signals as ports."""
    return host_port(
        clk,
        Stream.of(valid=cmd_valid, ready=cmd_ready, data=cmd_data),
        Stream.of(valid=rsp_valid, ready=rsp_ready, data=rsp_data),
        HostMemory.of(
            we=h_we,
            wkind=h_wkind,
            layer=h_layer,
            waddr=h_waddr,
            wdata=h_wdata,
            reading=h_reading,
            rkind=h_rkind,
            raddr=h_raddr,
            rdata=h_rdata,
        ),
        ConfigWrite.of(we=cfg_we, reg=cfg_reg, value=cfg_val),
        RunControl.of(
            reset_req=reset_req,
            run_req=run_req,
            drain_req=drain_req,
            run_steps=run_steps,
            done=sched_done,
            busy=sched_busy,
            pending=pending,
            cycles=cycles,
        ),
        lanes,
        coeff_beats,
    )


@block
def plasticity_test_top(
    clk,
    start,
    layer,
    done,
    current,
    clip_en,
    w_max,
    c_addr,
    c_data,
    pre_addr,
    pre_data,
    post_addr,
    post_data,
    w_raddr,
    w_rdata,
    w_we,
    w_waddr,
    w_wdata,
    geo: PlasticityGeometry,
):
    """:func:`~fireflyp.hdl.plasticity.plasticity_unit` with its memory ports flat."""
    return plasticity_unit(
        clk,
        start,
        layer,
        done,
        current,
        clip_en,
        w_max,
        ReadPort.of(raddr=c_addr, rdata=c_data),
        ReadPort.of(raddr=pre_addr, rdata=pre_data),
        ReadPort.of(raddr=post_addr, rdata=post_data),
        RamPort.of(raddr=w_raddr, rdata=w_rdata, we=w_we, waddr=w_waddr, wdata=w_wdata),
        geo,
    )
