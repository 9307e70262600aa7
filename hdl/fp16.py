"""IEEE 754 binary16 arithmetic units in MyHDL.

All units compute exactly what ``numpy.float16`` computes: round to nearest even,
subnormals in and out (no flush to zero), and one canonical NaN (``0x7E00``) for
every NaN result. Ports are 16-bit bit patterns.

Pipelined units (:func:`fp16_add`, :func:`fp16_mul`) are chains of combinational
sub-blocks with a register slot after each; ``latency`` says how many slots hold a
register, filled in a fixed order (:data:`ADD_SLOTS`, :data:`MUL_SLOTS`): 0 is fully
combinational, 1 registers the output, 2 adds the register after normalisation, 3 the
one after alignment (add) or after the significand product (mul); higher latencies cut
the remaining long sub-blocks (the adder's sum, ordering and leading-zero count; the
multiplier's operands, in front of its DSP48E1, its leading-zero count, and a second
register behind its product, the DSP48E1's PREG), and latencies beyond the slots add
output registers. Every latency computes the same
function. Results appear ``latency`` rising edges after the operands; a new pair may
enter every cycle. Where the registers go and what each buys in the timing estimate:
docs/timing.md.

Helpers for the engines are combinational: :func:`fp16_ge` (``a >= b``, false when
either is NaN), :func:`fp16_half` (``a * 0.5``, exact except where the result is
subnormal, then rounded to nearest even), :func:`fp16_clip` (``a`` clipped to
``[-limit, limit]``; NaN passes through).
"""

from __future__ import annotations

from myhdl import Signal, always, always_comb, block, concat, intbv

CANONICAL_NAN = 0x7E00
INF = 0x7C00
EXP_MAX = 31

# stage-1/2 special-case codes, resolved by the round-and-pack stage
NORMAL, IS_NAN, IS_INF, IS_ZERO = 0, 1, 2, 3


def _check_latency(latency: int) -> None:
    if isinstance(latency, bool) or not isinstance(latency, int) or latency < 0:
        raise ValueError(f"latency={latency!r}: must be an integer >= 0")


@block
def stage(clk, d, q, registered: bool):
    """A pipeline slot: ``q`` is ``d`` delayed one clock if ``registered``, else a wire.

    Ports: ``clk`` (in), ``d`` (in), ``q`` (out).
    """
    if registered:

        @always(clk.posedge)
        def reg():
            q.next = d

        return reg

    @always_comb
    def wire():
        q.next = d

    return wire


def _like(sig):
    if len(sig) > 1 and sig.min is not None and sig.min < 0:  # a signed value keeps its range
        return Signal(intbv(0, min=sig.min, max=sig.max))
    return Signal(intbv(0)[len(sig) :]) if len(sig) > 1 else Signal(bool(0))


@block
def round_pack(code, sign, exp, sig11, guard, sticky, y):
    """Round a normalised significand to nearest even and pack binary16.

    ``sig11`` carries the hidden bit at bit 10; when it is clear the value is
    subnormal (``exp`` is then 1) and packs with exponent field 0. Adding the
    round bit to the packed magnitude carries naturally from mantissa into
    exponent, from the largest subnormal into the smallest normal and from the
    largest normal into infinity. Ports: all in but ``y`` (out, 16 bits).
    """

    @always_comb
    def pack():
        mag = intbv(0)[15:]
        if code == IS_NAN:
            y.next = CANONICAL_NAN
        elif code == IS_INF:
            y.next = concat(sign, intbv(INF)[15:])
        elif code == IS_ZERO:
            y.next = concat(sign, intbv(0)[15:])
        elif exp >= EXP_MAX:
            y.next = concat(sign, intbv(INF)[15:])
        else:
            if sig11[10]:
                mag[:] = concat(exp[5:], sig11[10:])
            else:
                mag[:] = concat(intbv(0)[5:], sig11[10:])
            if guard and (sticky or sig11[0]):
                mag[:] = mag + 1
            y.next = concat(sign, mag)

    return pack


@block
def _delay_line(clk, d, q, cycles: int):
    """``q`` is ``d`` delayed by ``cycles`` registers (``cycles >= 0``)."""
    if cycles == 0:
        return stage(clk, d, q, False)
    chain = [d, *(_like(d) for _ in range(cycles - 1)), q]
    regs = []
    for i in range(cycles):  # a plain loop: MyHDL wants sub-blocks created in the block's own frame
        regs.append(stage(clk, chain[i], chain[i + 1], True))
    return regs


@block
def leading_zeros(x, count):
    """``count`` = the leading zeros of ``x`` (combinational), ``2^k - 1`` for ``x = 0``
    where ``2^k`` is the next power of two above ``len(x)`` (``x`` is counted padded to
    ``2^k`` bits that end in a 1). A tree: pairs of bits, then pairs of pairs, each level one
    small mux per count bit, so the depth grows with ``log2`` of the width (a halving
    search shifts before each test: a chain as long as the count has bits, each link a
    wide zero test and a shift). Ports: ``x`` (in), ``count`` (out, at least ``k`` bits)."""
    width = len(x)
    k = width.bit_length()
    padded = Signal(intbv(0)[1 << k :])
    parts = [_padded_with_one(x, padded)]
    level = []
    for i in range(1 << (k - 1)):  # a plain loop: MyHDL wants sub-blocks created in the block's own frame
        zero, first = Signal(bool(0)), Signal(intbv(0)[1:])
        parts.append(_zeros_of_pair(padded, i, zero, first, lowest=i == 0))
        level.append((zero, first))
    while len(level) > 1:
        merged = []
        for m in range(len(level) // 2):
            (zero_lo, count_lo), (zero_hi, count_hi) = level[2 * m], level[2 * m + 1]
            zero, both = Signal(bool(0)), Signal(intbv(0)[len(count_lo) + 1 :])
            parts.append(_zeros_of_halves(zero_hi, count_hi, count_lo, both))
            if m != 0:
                parts.append(_both_zero(zero_hi, zero_lo, zero))
            merged.append((zero, both))
        level = merged
    parts.append(_widened_count(level[0][1], count))
    return parts


@block
def _padded_with_one(x, padded):
    """``padded`` = ``x`` followed by 0s and a last 1 (so it is never 0)."""
    pad = len(padded) - len(x)

    @always_comb
    def pack():
        padded.next = concat(x, intbv(1)[pad:])

    return pack


@block
def _zeros_of_pair(padded, i: int, zero, first, lowest: bool):
    """Bits ``2i+1, 2i`` of ``padded``: both zero, and the leading zeros among them (0 or 1).
    The lowest node of each level drives no ``zero``: only its parent's ``zero`` would
    read it, and the lowest node's parent needs none (the padding ends in a 1)."""
    if lowest:

        @always_comb
        def lowest_leaf():
            first.next = padded[0] and not padded[1]  # (padded[0] is the padding's 1)

        return lowest_leaf

    @always_comb
    def leaf():
        zero.next = not (padded[2 * i + 1] or padded[2 * i])
        first.next = not padded[2 * i + 1]

    return leaf


@block
def _zeros_of_halves(zero_hi, count_hi, count_lo, count):
    """Two halves' leading zeros joined: all of the high half's and then the low half's,
    or the high half's."""

    @always_comb
    def join():
        if zero_hi:
            count.next = concat(True, count_lo)
        else:
            count.next = concat(False, count_hi)

    return join


@block
def _both_zero(zero_hi, zero_lo, zero):
    """``zero``: both halves are zero (not built for the lowest node of a level: see :func:`_zeros_of_pair`)."""

    @always_comb
    def both():
        zero.next = zero_hi and zero_lo

    return both


@block
def _widened_count(d, q):
    """``q`` = ``d``, zero-extended."""
    extra = len(q) - len(d)
    if extra == 0:

        @always_comb
        def same():
            q.next = d

        return same

    @always_comb
    def widen():
        q.next = concat(intbv(0)[extra:], d)

    return widen


ADD_SLOTS = ("output", "normalised", "aligned", "summed", "ordered", "counted")  # the order latency fills them


def _add_slots(latency: int) -> tuple[dict, int]:
    """The adder's register slots for ``latency``: which of :data:`ADD_SLOTS` hold a
    register (the first ``latency`` of them, in that order) and how many extra output
    registers follow. Latencies 1 to 3 place exactly the registers of the three-stage
    adder this one refines, so their netlists time as before; 4 to 6 split the sum, the
    ordering and the leading-zero count off instead of adding output registers
    (docs/timing.md)."""
    _check_latency(latency)
    used = {name: i < latency for i, name in enumerate(ADD_SLOTS)}
    return used, max(latency - len(ADD_SLOTS), 0)


@block
def _slot_group(clk, pairs, registered: bool):
    """One pipeline slot over several signals: ``[(d, q), ...]``."""
    regs = []
    for d, q in pairs:
        regs.append(stage(clk, d, q, registered))
    return regs


@block
def _classify(a, b, code):
    """The special case of the sum ``a + b`` (``code``: NaN, infinity or normal), for both
    adder fronts."""

    @always_comb
    def classify():
        mag_a = intbv(0)[15:]
        mag_b = intbv(0)[15:]
        mag_a[:] = a[15:0]
        mag_b[:] = b[15:0]
        a_nan = a[15:10] == EXP_MAX and a[10:0] != 0
        b_nan = b[15:10] == EXP_MAX and b[10:0] != 0
        a_inf = mag_a == INF
        b_inf = mag_b == INF
        if a_nan or b_nan or (a_inf and b_inf and a[15] != b[15]):
            code.next = IS_NAN
        elif a_inf or b_inf:
            code.next = IS_INF
        else:
            code.next = NORMAL

    return classify


@block
def _dropped(lo, shift, sticky):
    """``sticky``: whether a right shift of the 11-bit significand ``lo``, behind its three
    guard bits, by ``shift`` drops a set bit (bit k of ``lo`` sits at 2^(k + 3) and is
    dropped once the shift passes k + 3; written out: a loop's index would compare as a
    signed integer)."""

    @always_comb
    def drop():
        sticky.next = (
            (lo[0] and shift > 3)
            or (lo[1] and shift > 4)
            or (lo[2] and shift > 5)
            or (lo[3] and shift > 6)
            or (lo[4] and shift > 7)
            or (lo[5] and shift > 8)
            or (lo[6] and shift > 9)
            or (lo[7] and shift > 10)
            or (lo[8] and shift > 11)
            or (lo[9] and shift > 12)
            or (lo[10] and shift > 13)
        )

    return drop


@block
def _lut_front(clk, a, b, c3q, s3q, z3q, e3q, total3q, used):
    """The adder's order, align and sum sub-blocks in LUTs, with their slots: the
    smaller significand shifted right (its sticky bit kept), then one carry chain."""
    # order -> slot "ordered": special cases, the operand of larger magnitude first, and
    # the alignment shift (the exponents' difference, taken beside the magnitude compare)
    c0, s0, z0, sub0 = Signal(intbv(0)[2:]), Signal(bool(0)), Signal(bool(0)), Signal(bool(0))
    hi0, lo0, shift0 = Signal(intbv(0)[15:]), Signal(intbv(0)[15:]), Signal(intbv(0)[5:])
    c0q, s0q, z0q, sub0q, hi0q, lo0q, shift0q = map(_like, (c0, s0, z0, sub0, hi0, lo0, shift0))
    classified = _classify(a, b, c0)

    @always_comb
    def order():
        # (the effective exponents are variables here: signals of their own would reach
        # this block a delta cycle after the operands, and the difference taken for the
        # larger operand could go negative in simulation before the compare settles)
        mag_a = intbv(0)[15:]
        mag_b = intbv(0)[15:]
        e_a = intbv(0)[5:]
        e_b = intbv(0)[5:]
        mag_a[:] = a[15:0]
        mag_b[:] = b[15:0]
        e_a[:] = a[15:10]  # subnormals: effective exponent 1
        if a[15:10] == 0:
            e_a[:] = 1
        e_b[:] = b[15:10]
        if b[15:10] == 0:
            e_b[:] = 1
        if mag_b > mag_a:  # ('big' and 'small' are Verilog keywords: hi and lo)
            hi0.next = mag_b
            lo0.next = mag_a
            s0.next = b[15]
            shift0.next = e_b - e_a
        else:
            hi0.next = mag_a
            lo0.next = mag_b
            s0.next = a[15]
            shift0.next = e_a - e_b
        z0.next = a[15] and b[15]  # the sign of an exact zero sum
        sub0.next = a[15] != b[15]

    # align -> slot "aligned": significands with 3 guard bits, the smaller one shifted
    c1, s1, z1, sub1, e1 = (
        Signal(intbv(0)[2:]),
        Signal(bool(0)),
        Signal(bool(0)),
        Signal(bool(0)),
        Signal(intbv(0)[5:]),
    )
    hi1, lo1 = Signal(intbv(0)[14:]), Signal(intbv(0)[14:])
    c1q, s1q, z1q, sub1q, e1q, hi1q, lo1q = map(_like, (c1, s1, z1, sub1, e1, hi1, lo1))
    lo_sig, lo_dropped = Signal(intbv(0)[11:]), Signal(bool(0))  # the smaller significand, its sticky bit

    @always_comb
    def unpack_lo():
        lo_sig.next = concat(intbv(1)[1:], lo0q[10:0])  # subnormal: no hidden bit
        if lo0q[15:10] == 0:
            lo_sig.next = concat(intbv(0)[1:], lo0q[10:0])

    dropped = _dropped(lo_sig, shift0q, lo_dropped)

    @always_comb
    def align():
        e_hi = intbv(0)[5:]
        sig_hi = intbv(0)[14:]
        sig_lo = intbv(0)[14:]
        aligned = intbv(0)[14:]
        # subnormals: no hidden bit, effective exponent 1
        if hi0q[15:10] == 0:
            e_hi[:] = 1
            sig_hi[:] = concat(intbv(0)[1:], hi0q[10:0], intbv(0)[3:])
        else:
            e_hi[:] = hi0q[15:10]
            sig_hi[:] = concat(intbv(1)[1:], hi0q[10:0], intbv(0)[3:])
        if lo0q[15:10] == 0:
            sig_lo[:] = concat(intbv(0)[1:], lo0q[10:0], intbv(0)[3:])
        else:
            sig_lo[:] = concat(intbv(1)[1:], lo0q[10:0], intbv(0)[3:])
        aligned[:] = sig_lo >> shift0q  # 0 once the shift reaches 14
        if lo_dropped:  # the sticky bit
            aligned[0] = 1
        c1.next = c0q
        s1.next = s0q
        z1.next = z0q
        sub1.next = sub0q
        e1.next = e_hi
        hi1.next = sig_hi
        lo1.next = aligned

    # sum -> slot "summed": hi + lo or hi - lo as one carry chain, hi + (lo ^ sub) + sub
    c3, s3, z3, e3, total3 = (
        Signal(intbv(0)[2:]),
        Signal(bool(0)),
        Signal(bool(0)),
        Signal(intbv(0)[5:]),
        Signal(intbv(0)[15:]),
    )

    @always_comb
    def add_or_subtract():
        flip = intbv(0)[14:]  # lo, inverted for a subtraction
        wide_hi = intbv(0)[15:]
        wide_lo = intbv(0)[15:]
        carry_in = intbv(0)[15:]
        chain = intbv(0)[15:]
        if sub1q:
            flip[:] = lo1q ^ 0x3FFF
        else:
            flip[:] = lo1q
        wide_hi[:] = concat(intbv(0)[1:], hi1q)
        wide_lo[:] = concat(intbv(0)[1:], flip)
        carry_in[:] = concat(intbv(0)[14:], sub1q)
        chain[:] = wide_hi + wide_lo + carry_in
        if sub1q:
            chain[14] = 0  # hi >= lo: the subtraction's carry out is always 1, not a bit
        total3.next = chain
        c3.next = c1q
        s3.next = s1q
        z3.next = z1q
        e3.next = e1q

    ordered = _slot_group(
        clk,
        list(zip((c0, s0, z0, sub0, hi0, lo0, shift0), (c0q, s0q, z0q, sub0q, hi0q, lo0q, shift0q))),
        used["ordered"],
    )
    aligned = _slot_group(
        clk, list(zip((c1, s1, z1, sub1, e1, hi1, lo1), (c1q, s1q, z1q, sub1q, e1q, hi1q, lo1q))), used["aligned"]
    )
    summed = _slot_group(clk, list(zip((c3, s3, z3, e3, total3), (c3q, s3q, z3q, e3q, total3q))), used["summed"])
    return classified, order, unpack_lo, dropped, align, add_or_subtract, ordered, aligned, summed


def _alignment_step(d: int, subtract: bool) -> int:
    """The DSP adder's alignment factor for an exponent difference ``d``:
    2^(17 - min(d, 14)), negated for a subtraction, as a 19-bit two's-complement pattern."""
    value = 1 << (17 - min(d, 14))
    return (-value) & ((1 << 19) - 1) if subtract else value


# indexed by {32 + d, subtract} (7 bits) and by 32 + d (6 bits), d taken mod 32 (32 + d
# is the difference as computed, never negative): LUTs, where an arithmetic decode of
# 17 - d and its negation would be carry chains
_STEPS = tuple(_alignment_step((key >> 1) % 32, bool(key & 1)) for key in range(128))
_SHIFTS = tuple(min(d % 32, 14) for d in range(64))


@block
def _rom(key, out, table: tuple):
    @always_comb
    def look_up():
        out.next = table[int(key)]

    return look_up


@block
def _dsp_front(clk, a, b, c3q, s3q, z3q, e3q, total3q, used):
    """The adder's order, align and sum sub-blocks on a DSP48E1, with their slots.

    The smaller significand ``lo`` is aligned by a multiply instead of a shifter:
    ``lo * 2^(17 - d)`` is ``lo << 3`` (the three guard bits) shifted right by ``d`` and
    scaled by 2^14, so its bits from 2^14 up are what the shifter keeps and the bits
    below are what it drops. The post-adder adds the larger significand ``hi * 2^17``;
    a subtraction multiplies by -2^(17 - d) instead (no operand is inverted). Bits 28..14
    of ``P`` are the sum the LUT form computes with the sticky bit ORed in after the
    chain instead of before it: for a sum, ``(hi + t) | s`` = ``hi + (t | s)`` and for a
    difference ``(hi - t - s) | s`` = ``hi - (t | s)``, as ``hi`` has its guard bits 0
    (``t`` the kept bits, ``s`` the sticky bit, the borrow of the dropped bits). The
    sticky bit is found beside the multiply, from ``lo`` and ``d``.

    Slots: "ordered" holds the DSP48E1's operands (AREG / BREG), "aligned" its product
    (MREG) and the larger significand (its C operand), "summed" its post-adder's sum
    (PREG); Yosys absorbs all four registers at latency 6. The
    exponents' difference is decoded both ways beside the magnitude compare, which then
    only picks one."""
    # the exponents' difference both ways (as 32 + d) and its decodes
    d_ab, d_ba = Signal(intbv(0)[6:]), Signal(intbv(0)[6:])  # 32 + the difference
    key_ab, key_ba = Signal(intbv(0)[7:]), Signal(intbv(0)[7:])
    step_ab, step_ba = Signal(intbv(0)[19:]), Signal(intbv(0)[19:])
    shift_ab, shift_ba = Signal(intbv(0)[4:]), Signal(intbv(0)[4:])

    c0 = Signal(intbv(0)[2:])
    classified = _classify(a, b, c0)

    @always_comb
    def differences():
        e_a = intbv(0)[5:]
        e_b = intbv(0)[5:]
        e_a[:] = a[15:10]  # subnormals: effective exponent 1
        if a[15:10] == 0:
            e_a[:] = 1
        e_b[:] = b[15:10]
        if b[15:10] == 0:
            e_b[:] = 1
        d_ab.next = concat(intbv(1)[1:], e_a) - e_b  # 32 + the difference: never negative
        d_ba.next = concat(intbv(1)[1:], e_b) - e_a

    @always_comb
    def keys():
        key_ab.next = concat(d_ab, a[15] != b[15])
        key_ba.next = concat(d_ba, a[15] != b[15])

    decodes = [
        _rom(key_ab, step_ab, _STEPS),
        _rom(key_ba, step_ba, _STEPS),
        _rom(d_ab, shift_ab, _SHIFTS),
        _rom(d_ba, shift_ba, _SHIFTS),
    ]

    # order -> slot "ordered": special cases, the larger magnitude (unpacked behind the
    # slot), the smaller significand, the alignment factor and the shift for the sticky bit
    s0, z0 = Signal(bool(0)), Signal(bool(0))
    hi0, lo0 = Signal(intbv(0)[15:]), Signal(intbv(0)[11:])
    step0, shift0 = Signal(intbv(0)[19:]), Signal(intbv(0)[4:])  # step0: a signed 19-bit value
    c0q, s0q, z0q, hi0q, lo0q, step0q, shift0q = map(_like, (c0, s0, z0, hi0, lo0, step0, shift0))

    @always_comb
    def order():
        mag_a = intbv(0)[15:]
        mag_b = intbv(0)[15:]
        sig_a = intbv(0)[11:]
        sig_b = intbv(0)[11:]
        mag_a[:] = a[15:0]
        mag_b[:] = b[15:0]
        sig_a[:] = concat(intbv(1)[1:], a[10:0])  # subnormals: no hidden bit
        if a[15:10] == 0:
            sig_a[:] = concat(intbv(0)[1:], a[10:0])
        sig_b[:] = concat(intbv(1)[1:], b[10:0])
        if b[15:10] == 0:
            sig_b[:] = concat(intbv(0)[1:], b[10:0])
        if mag_b > mag_a:  # ('big' and 'small' are Verilog keywords: hi and lo)
            hi0.next = mag_b
            lo0.next = sig_a
            s0.next = b[15]
            step0.next = step_ba
            shift0.next = shift_ba
        else:
            hi0.next = mag_a
            lo0.next = sig_b
            s0.next = a[15]
            step0.next = step_ab
            shift0.next = shift_ab
        z0.next = a[15] and b[15]  # the sign of an exact zero sum

    # align -> slot "aligned": the product lo * step, the larger operand unpacked, the sticky bit
    c1, s1, z1, e1, st1 = (
        Signal(intbv(0)[2:]),
        Signal(bool(0)),
        Signal(bool(0)),
        Signal(intbv(0)[5:]),
        Signal(bool(0)),
    )
    hi1 = Signal(intbv(0)[11:])
    m1 = Signal(intbv(0, min=-(1 << 30), max=1 << 30))
    c1q, s1q, z1q, e1q, st1q, hi1q, m1q = map(_like, (c1, s1, z1, e1, st1, hi1, m1))

    @always_comb
    def align():
        m1.next = concat(intbv(0)[1:], lo0q).signed() * step0q.signed()
        # the larger operand unpacked behind the register (logic, so its delay line
        # does not become a shift register); subnormal: exponent 1, no hidden bit
        if hi0q[15:10] == 0:
            e1.next = 1
            hi1.next = concat(intbv(0)[1:], hi0q[10:0])
        else:
            e1.next = hi0q[15:10]
            hi1.next = concat(intbv(1)[1:], hi0q[10:0])
        c1.next = c0q
        s1.next = s0q
        z1.next = z0q

    # sum -> slot "summed": the post-adder, hi * 2^17 + lo * step; bits 28..14 with the
    # sticky bit ORed into bit 0 are the sum with three guard bits
    c3, s3, z3, e3 = Signal(intbv(0)[2:]), Signal(bool(0)), Signal(bool(0)), Signal(intbv(0)[5:])
    st3, st3q = Signal(bool(0)), Signal(bool(0))
    # the post-adder's whole P, so that its register is the DSP48E1's PREG (a slice in
    # front of it would leave the register in the fabric); only bits 28..14 are used
    dsp_p = Signal(intbv(0, min=-(1 << 30), max=1 << 30))
    dsp_pq = _like(dsp_p)
    c_port = Signal(intbv(0, min=-(1 << 30), max=1 << 30))  # signed, so the sum extends m1q's sign

    @always_comb
    def widen():
        c_port.next = concat(intbv(0)[3:], hi1q, intbv(0)[17:]).signed()

    @always_comb
    def add_or_subtract():
        dsp_p.next = c_port + m1q
        c3.next = c1q
        s3.next = s1q
        z3.next = z1q
        e3.next = e1q
        st3.next = st1q

    @always_comb
    def jam():
        t = intbv(0)[15:]
        # (the bits below 2^14 are the ones the alignment drops, the sticky bit is found
        # from the operands instead; the sign bits are 0, a sum of magnitudes)
        t[:] = dsp_pq[29:14]
        if st3q:
            t[0] = 1
        total3q.next = t

    ordered = _slot_group(
        clk,
        list(zip((c0, s0, z0, hi0, lo0, step0, shift0), (c0q, s0q, z0q, hi0q, lo0q, step0q, shift0q))),
        used["ordered"],
    )
    aligned = _slot_group(
        clk, list(zip((c1, s1, z1, e1, st1, hi1, m1), (c1q, s1q, z1q, e1q, st1q, hi1q, m1q))), used["aligned"]
    )
    summed = _slot_group(
        clk, list(zip((c3, s3, z3, e3, st3, dsp_p), (c3q, s3q, z3q, e3q, st3q, dsp_pq))), used["summed"]
    )
    dropped = _dropped(lo0q, shift0q, st1)  # the sticky bit, beside the multiply
    return (
        classified,
        differences,
        keys,
        decodes,
        order,
        align,
        dropped,
        widen,
        add_or_subtract,
        jam,
        ordered,
        aligned,
        summed,
    )


@block
def fp16_add(clk, a, b, y, latency: int = 2, dsp: bool = False):
    """``y = a + b`` in binary16, ``latency`` cycles later.

    Six combinational sub-blocks, each followed by a register slot that
    :func:`_add_slots` fills or leaves a wire: order (classify, compare magnitudes,
    swap, the exponents' difference) -> align (unpack, shift the smaller significand
    right with its sticky bit)
    -> sum (add or subtract as one carry chain) -> count (the leading zeros and the
    shift they allow, bounded by the exponent) -> normalise (the shift) -> round to
    nearest even and pack.

    ``dsp``: order, align and sum on a DSP48E1 instead of a shifter and a carry chain
    (:func:`_dsp_front`): the same function, the same slots and latency.

    Ports: ``clk`` (in), ``a``, ``b`` (in, 16 bits), ``y`` (out, 16 bits).
    """
    used, extra = _add_slots(latency)
    front = _dsp_front if dsp else _lut_front
    c3q, s3q, z3q, e3q, total3q = (
        Signal(intbv(0)[2:]),
        Signal(bool(0)),
        Signal(bool(0)),
        Signal(intbv(0)[5:]),
        Signal(intbv(0)[15:]),
    )
    summed = front(clk, a, b, c3q, s3q, z3q, e3q, total3q, used)

    # count -> slot "counted": how far to shift, and the exponent after it
    c4, s4, total4 = Signal(intbv(0)[2:]), Signal(bool(0)), Signal(intbv(0)[15:])
    shift4, e4 = Signal(intbv(0)[5:]), Signal(intbv(0)[6:])
    c4q, s4q, total4q, shift4q, e4q = map(_like, (c4, s4, total4, shift4, e4))

    lz3 = Signal(intbv(0)[5:])  # leading zeros of total[13:0] (15 when it is 0)
    counter = leading_zeros(total3q(14, 0), lz3)

    @always_comb
    def count():
        e = intbv(0)[6:]
        shift = intbv(0)[5:]
        ex = intbv(0)[5:]
        e[:] = concat(intbv(0)[1:], e3q)
        c4.next = c3q
        s4.next = s3q
        total4.next = total3q
        if c3q == NORMAL and total3q == 0:
            c4.next = IS_ZERO
            s4.next = z3q
        if total3q[14]:
            e4.next = e + 1  # a carry out: one right shift, in the normalise stage
        else:
            # the left shift stops at exponent 1: below that the result is subnormal
            # (the exponent after it is found beside the comparison, not behind it)
            if lz3 < e3q:
                shift[:] = lz3
                ex[:] = e3q - lz3
            elif e3q != 0:  # (e3q is 0 only in an unfilled pipeline)
                shift[:] = e3q - 1
                ex[:] = 1
            e4.next = concat(intbv(0)[1:], ex)
        shift4.next = shift

    # normalise -> slot "normalised" (in _round_and_output)
    c2, s2, e2, sig2, g2, st2 = _normalised_signals()

    @always_comb
    def normalise():
        norm = intbv(0)[14:]
        c2.next = c4q
        s2.next = s4q
        e2.next = e4q
        if total4q[14]:
            norm[:] = total4q[15:1]
            norm[0] = total4q[1] or total4q[0]
        else:
            # (masked: in a MyHDL delta cycle the count may still be the last operand's)
            norm[:] = (total4q[14:0] << shift4q) & intbv(0x3FFF)[14:]
        sig2.next = norm[14:3]
        g2.next = norm[2]
        st2.next = norm[1] or norm[0]

    counted = _slot_group(
        clk, list(zip((c4, s4, total4, shift4, e4), (c4q, s4q, total4q, shift4q, e4q))), used["counted"]
    )
    rest = _round_and_output(
        clk, c2, s2, e2, sig2, g2, st2, y, int(used["normalised"]) + 2 * int(used["output"]), extra
    )
    return summed, counter, count, normalise, counted, rest


def _normalised_signals():
    """What stage 2 of both units hands on: special-case code, sign, exponent,
    11-bit significand (hidden bit at bit 10), guard bit, sticky bit."""
    return (
        Signal(intbv(0)[2:]),
        Signal(bool(0)),
        Signal(intbv(0)[6:]),
        Signal(intbv(0)[11:]),
        Signal(bool(0)),
        Signal(bool(0)),
    )


@block
def _round_and_output(clk, code, sign, exp, sig11, guard, sticky, y, registers: int, extra: int):
    """The slot after normalisation (``registers`` bit 0), round-and-pack, the output slot
    (bit 1) and ``extra`` more output registers."""
    reg2, reg3 = bool(registers & 1), bool(registers & 2)
    held = [_like(s) for s in (code, sign, exp, sig11, guard, sticky)]
    slots = []
    for d, q in zip((code, sign, exp, sig11, guard, sticky), held):
        slots.append(stage(clk, d, q, reg2))
    packed = _like(y)
    return slots, round_pack(*held, packed), _delay_line(clk, packed, y, int(reg3) + extra)


MUL_SLOTS = ("output", "normalised", "product", "unpacked", "counted", "zeros", "held")  # the order latency fills them


def _mul_slots(latency: int) -> tuple[dict, int]:
    """The multiplier's register slots for ``latency``, as :func:`_add_slots`: latencies
    1 to 3 place the registers of the earlier three-stage multiplier (3: the product
    register, the DSP48E1's MREG); 4 adds the operand registers in front of the
    product (AREG/BREG), 5 splits the normaliser's leading-zero count from its shift, 6
    the count from the plan behind it, and 7 holds the product once more (the DSP48E1's
    PREG: the count then starts from the DSP's fast clock-to-out, not from MREG
    through its adder)."""
    _check_latency(latency)
    used = {name: i < latency for i, name in enumerate(MUL_SLOTS)}
    return used, max(latency - len(MUL_SLOTS), 0)


@block
def fp16_mul(clk, a, b, y, latency: int = 2):
    """``y = a * b`` in binary16, ``latency`` cycles later.

    Sub-blocks, each followed by a register slot :func:`_mul_slots` fills or leaves a
    wire: unpack (significands with their hidden bits, exponents) -> the 11x11
    significand product (what Yosys maps to one DSP48E1, its operand and product
    registers absorbed as AREG/BREG and MREG) beside the exponents' sum and the special
    cases -> leading (the
    product's leading zeros, :func:`leading_zeros`) -> plan (the shift and exponent they
    give, or the right shift below 2^-14 with its sticky bit, taken from the bits it
    drops) -> normalise (the shift) -> round to nearest even and pack.

    Ports: ``clk`` (in), ``a``, ``b`` (in, 16 bits), ``y`` (out, 16 bits).
    """
    used, extra = _mul_slots(latency)

    # unpack -> slot "unpacked" (the special cases and the exponents' sum are found behind
    # it, from the unpacked fields, beside the product)
    s0 = Signal(bool(0))
    ea0, eb0 = Signal(intbv(0)[5:]), Signal(intbv(0)[5:])
    sig_a, sig_b = Signal(intbv(0)[11:]), Signal(intbv(0)[11:])
    s0q, ea0q, eb0q, sig_aq, sig_bq = map(_like, (s0, ea0, eb0, sig_a, sig_b))

    @always_comb
    def unpack():
        s0.next = a[15] != b[15]
        if a[15:10] == 0:
            ea0.next = 1
            sig_a.next = concat(intbv(0)[1:], a[10:0])
        else:
            ea0.next = a[15:10]
            sig_a.next = concat(intbv(1)[1:], a[10:0])
        if b[15:10] == 0:
            eb0.next = 1
            sig_b.next = concat(intbv(0)[1:], b[10:0])
        else:
            eb0.next = b[15:10]
            sig_b.next = concat(intbv(1)[1:], b[10:0])

    # the product -> slot "product"
    c1, s1 = Signal(intbv(0)[2:]), Signal(bool(0))
    prod1, esum1 = Signal(intbv(0)[22:]), Signal(intbv(0)[6:])
    c1q, s1q, prod1q, esum1q = map(_like, (c1, s1, prod1, esum1))

    @always_comb
    def multiply():
        # an exponent field of 31 stays 31 in ea/eb; a significand of 0 is a zero
        a_nan = ea0q == EXP_MAX and sig_aq[10:0] != 0
        b_nan = eb0q == EXP_MAX and sig_bq[10:0] != 0
        a_inf = ea0q == EXP_MAX and sig_aq[10:0] == 0
        b_inf = eb0q == EXP_MAX and sig_bq[10:0] == 0
        a_zero = sig_aq == 0
        b_zero = sig_bq == 0
        if a_nan or b_nan or (a_inf and b_zero) or (b_inf and a_zero):
            c1.next = IS_NAN
        elif a_inf or b_inf:
            c1.next = IS_INF
        elif a_zero or b_zero:
            c1.next = IS_ZERO
        else:
            c1.next = NORMAL
        prod1.next = sig_aq * sig_bq
        s1.next = s0q
        esum1.next = ea0q + eb0q

    # -> slot "held": the product once more (PREG), beside what travels with it
    c1h, s1h, prod1h, esum1h = map(_like, (c1q, s1q, prod1q, esum1q))

    # leading -> slot "zeros": the product's leading zeros (the sticky bit of a right
    # shift is found in plan, straight from the bits the shift drops)
    c5, s5, prod5, esum5 = Signal(intbv(0)[2:]), Signal(bool(0)), Signal(intbv(0)[22:]), Signal(intbv(0)[6:])
    lz5 = Signal(intbv(0)[6:])
    c5q, s5q, prod5q, esum5q, lz5q = map(_like, (c5, s5, prod5, esum5, lz5))
    counter = leading_zeros(prod1h, lz5)

    @always_comb
    def leading():
        c5.next = c1h
        s5.next = s1h
        prod5.next = prod1h
        esum5.next = esum1h

    # plan -> slot "counted": the shift (left, or right below 2^-14), the exponent, sticky
    c4, s4, prod4, e4 = Signal(intbv(0)[2:]), Signal(bool(0)), Signal(intbv(0)[22:]), Signal(intbv(0)[6:])
    shift4, right4, sticky4 = Signal(intbv(0)[6:]), Signal(bool(0)), Signal(bool(0))
    c4q, s4q, prod4q, e4q, shift4q, right4q, sticky4q = map(_like, (c4, s4, prod4, e4, shift4, right4, sticky4))

    @always_comb
    def plan():
        limit = intbv(0)[6:]
        shift = intbv(0)[6:]
        exp = intbv(0)[6:]
        # With the leading one moved to bit 21 the biased exponent is
        # esum - 14 - lz; below 1 the value is subnormal and is aligned to
        # exponent 1 instead (a shorter left shift, or a right shift).
        # One left shifter serves both left cases (the amount is chosen first).
        limit[:] = lz5q + 15
        exp[:] = 1
        if esum5q >= limit:
            shift[:] = lz5q
            exp[:] = esum5q - limit
            exp[:] = exp + 1
        elif esum5q >= 15:
            shift[:] = esum5q - 15
        right4.next = esum5q < 15
        if esum5q < 15:
            # below 2^-14: align right by 15 - esum (at most 13, as esum >= 2)
            shift[:] = 15 - esum5q
        # sticky: a set bit among the 15 - esum the right shift drops, i.e. bit i with
        # esum + i < 15 (each term a function of esum alone, beside the shift's subtraction)
        # (written out: a loop's index would compare as a 32-bit signed integer in Verilog)
        sticky4.next = (
            (prod5q[0] and esum5q < 15)
            or (prod5q[1] and esum5q < 14)
            or (prod5q[2] and esum5q < 13)
            or (prod5q[3] and esum5q < 12)
            or (prod5q[4] and esum5q < 11)
            or (prod5q[5] and esum5q < 10)
            or (prod5q[6] and esum5q < 9)
            or (prod5q[7] and esum5q < 8)
            or (prod5q[8] and esum5q < 7)
            or (prod5q[9] and esum5q < 6)
            or (prod5q[10] and esum5q < 5)
            or (prod5q[11] and esum5q < 4)
            or (prod5q[12] and esum5q < 3)
        )
        shift4.next = shift
        e4.next = exp
        c4.next = c5q
        s4.next = s5q
        prod4.next = prod5q

    # normalise -> slot "normalised" (in _round_and_output)
    c2, s2, e2, sig2, g2, st2 = _normalised_signals()

    @always_comb
    def normalise():
        norm = intbv(0)[22:]
        if right4q:
            norm[:] = prod4q >> shift4q
            if sticky4q:
                norm[0] = 1
        else:
            # (masked: in a MyHDL delta cycle the count may still be the last product's)
            norm[:] = (prod4q << shift4q) & intbv(0x3FFFFF)[22:]
        e2.next = e4q
        c2.next = c4q
        s2.next = s4q
        sig2.next = norm[22:11]
        g2.next = norm[10]
        st2.next = norm[10:0] != 0

    unpacked = _slot_group(
        clk, list(zip((s0, ea0, eb0, sig_a, sig_b), (s0q, ea0q, eb0q, sig_aq, sig_bq))), used["unpacked"]
    )
    product = _slot_group(clk, list(zip((c1, s1, prod1, esum1), (c1q, s1q, prod1q, esum1q))), used["product"])
    held = _slot_group(clk, list(zip((c1q, s1q, prod1q, esum1q), (c1h, s1h, prod1h, esum1h))), used["held"])
    zeros = _slot_group(clk, list(zip((c5, s5, prod5, esum5, lz5), (c5q, s5q, prod5q, esum5q, lz5q))), used["zeros"])
    counted = _slot_group(
        clk,
        list(zip((c4, s4, prod4, e4, shift4, right4, sticky4), (c4q, s4q, prod4q, e4q, shift4q, right4q, sticky4q))),
        used["counted"],
    )
    rest = _round_and_output(
        clk, c2, s2, e2, sig2, g2, st2, y, int(used["normalised"]) + 2 * int(used["output"]), extra
    )
    return unpack, multiply, counter, leading, plan, normalise, unpacked, product, held, zeros, counted, rest


@block
def fp16_ge(a, b, y):
    """``y = a >= b`` (combinational); false if either operand is NaN; ``-0 >= +0``.

    Ports: ``a``, ``b`` (in, 16 bits), ``y`` (out, bool).
    """

    @always_comb
    def compare():
        a_nan = a[15:10] == EXP_MAX and a[10:0] != 0
        b_nan = b[15:10] == EXP_MAX and b[10:0] != 0
        both_zero = a[15:0] == 0 and b[15:0] == 0
        if a_nan or b_nan:
            y.next = 0
        elif both_zero:
            y.next = 1
        elif a[15] != b[15]:
            y.next = b[15]  # a positive, b negative
        elif a[15]:
            y.next = a[15:0] <= b[15:0]  # both negative: smaller magnitude is larger
        else:
            y.next = a[15:0] >= b[15:0]

    return compare


@block
def fp16_half(a, y):
    """``y = a * 0.5`` (combinational): an exponent decrement for normals above
    2^-13, else a one-bit right shift of the significand rounded to nearest even.

    Ports: ``a`` (in, 16 bits), ``y`` (out, 16 bits).
    """

    @always_comb
    def halve():
        sig = intbv(0)[11:]
        halved = intbv(0)[11:]
        exp = intbv(0)[5:]
        if a[15:10] == EXP_MAX:
            if a[10:0] != 0:
                y.next = CANONICAL_NAN
            else:
                y.next = a
        elif a[15:10] >= 2:
            exp[:] = a[15:10] - 1
            y.next = concat(a[15], exp, a[10:0])
        else:
            # exponent field 0 or 1: the result is subnormal; its bits are the
            # 11-bit significand (hidden bit included) shifted right once.
            sig[:] = concat(intbv(0)[1:], a[10:0])
            if a[15:10] == 1:
                sig[10] = 1
            halved[:] = sig >> 1
            if sig[0] and halved[0]:
                halved[:] = halved + 1  # tie: round to even
            y.next = concat(a[15], intbv(0)[4:], halved)

    return halve


@block
def fp16_clip(a, limit, y):
    """``y = min(max(a, -limit), limit)`` for ``limit > 0`` (combinational); NaN
    passes through unchanged as the canonical NaN.

    Ports: ``a``, ``limit`` (in, 16 bits), ``y`` (out, 16 bits).
    """

    @always_comb
    def clip():
        if a[15:10] == EXP_MAX and a[10:0] != 0:
            y.next = CANONICAL_NAN
        elif a[15:0] > limit[15:0]:
            y.next = concat(a[15], limit[15:0])
        else:
            y.next = a

    return clip
