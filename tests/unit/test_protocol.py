"""The CAN protocol: E2E Profile 1 against autosar-e2e, the codec against cantools, bus load."""
from __future__ import annotations

import random

import cantools
import e2e as autosar_e2e
import pytest
from hypothesis import given
from hypothesis import strategies as st

from lander_rt.loop import PERIOD_S, STATUS_EVERY_TICKS
from lander_rt.protocol import e2e
from lander_rt.protocol.busload import BusOverloaded, bus_load, check_bus_load, frame_bits
from lander_rt.protocol.acceptance import Acceptance
from lander_rt.protocol.codec import DBC_PATH, STATE_FRAMES, FrameError, default_protocol
from lander_rt.protocol.rejection import Rejection, RejectionCounts

PROTOCOL = default_protocol()
DB = cantools.database.load_file(str(DBC_PATH))
CONTROL_FRAMES = ["TorqueCommand", "HipState", "KneeState", "FootForce", "NodeCommand", "ControllerStatus",
                  "PlantStatus", "NodeChallenge", "TickRequest"]


def test_crc8_check_value():
    # CRC-8/SAE-J1850 catalogue check value of "123456789".
    assert e2e.crc8_sae_j1850(b"123456789") == 0x4B


def protected(data: bytes, data_id: int, counter: int) -> bytearray:
    """Raw bytes with our E2E header: the counter in byte 1's low nibble, the CRC in byte 0."""
    frame = bytearray(data)
    frame[1] = (frame[1] & 0xF0) | counter
    frame[0] = e2e.p01_crc(frame, e2e.data_id_start(data_id))
    return frame


@given(data=st.binary(min_size=8, max_size=8), data_id=st.integers(0, 0xFFFF), counter=st.integers(0, 14))
def test_profile1_crc_equals_autosar_e2e(data, data_id, counter):
    ours = protected(data, data_id, counter)
    theirs = bytearray(data)
    theirs[1] = (theirs[1] & 0xF0) | counter
    autosar_e2e.p01.e2e_p01_protect(theirs, data_id, data_id_mode=autosar_e2e.p01.E2E_P01_DATAID_BOTH,
                                    increment_counter=False)
    assert ours == theirs


def signal_values(name: str):
    codec = PROTOCOL[name]
    return st.tuples(*[st.floats(s.minimum, s.maximum, allow_nan=False) for s in codec.signals])


@pytest.mark.parametrize("name", CONTROL_FRAMES)
@given(data=st.data())
def test_every_frame_round_trips_within_resolution_and_matches_cantools(name, data):
    codec = PROTOCOL[name]
    values = data.draw(signal_values(name))
    counter = data.draw(st.integers(0, 14))
    frame = codec.encode(values, counter)
    got_counter, decoded = codec.decode(frame)
    assert got_counter == counter
    for s, v, d in zip(codec.signals, values, decoded):
        assert abs(d - v) <= s.scale / 2 + 1e-12, s.name
    assert decoded == codec.quantize(values)
    # cantools reads the same bytes to the same values, CRC and counter included.
    ref = DB.decode_message(codec.frame_id, frame, scaling=True)
    assert ref["Counter"] == counter and ref["Crc"] == frame[0]
    for s, d in zip(codec.signals, decoded):
        assert ref[s.name] == pytest.approx(d, abs=1e-9)
    # and cantools' encoding of those values, protected by the reference AUTOSAR E2E library
    # (its CRC computed there, not read back from our frame), gives our frame byte for byte.
    theirs = bytearray(DB.encode_message(codec.frame_id, {**ref, "Crc": 0}, scaling=True, strict=False))
    autosar_e2e.p01.e2e_p01_protect(theirs, codec.frame_id, data_id_mode=autosar_e2e.p01.E2E_P01_DATAID_BOTH,
                                    increment_counter=False)
    assert bytes(theirs) == frame


@pytest.mark.parametrize("name", ["TorqueCommand", "HipState", "KneeState", "FootForce"])
@given(data=st.data())
def test_every_out_of_range_value_is_refused(name, data):
    codec = PROTOCOL[name]
    i = data.draw(st.integers(0, len(codec.signals) - 1))
    s = codec.signals[i]
    bad = data.draw(st.one_of(st.floats(max_value=s.minimum - s.scale, allow_nan=False, allow_infinity=False),
                              st.floats(min_value=s.maximum + s.scale, allow_nan=False, allow_infinity=False)))
    values = [0.0] * len(codec.signals)
    values[i] = bad
    with pytest.raises(ValueError, match=s.name):
        codec.encode(values, 0)


@pytest.mark.parametrize("name", ["TorqueCommand", "HipState", "FootForce"])
def test_corrupt_short_and_out_of_range_frames_raise_with_their_kind(name):
    codec = PROTOCOL[name]
    frame = bytearray(codec.encode([1.0] * len(codec.signals), 3))
    rng = random.Random(1)
    for _ in range(200):  # every single-bit flip of the payload is caught by the CRC
        bad = bytearray(frame)
        bit = rng.randrange(8, 64)
        bad[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(FrameError) as exc:
            codec.decode(bytes(bad))
        assert exc.value.reason == Rejection.CRC  # the CRC is checked first, and CRC-8 catches every 1-bit flip
    with pytest.raises(FrameError) as exc:
        codec.decode(bytes(frame[:7]))
    assert exc.value.reason == Rejection.LENGTH
    s = codec.signals[0]
    raw = round((s.maximum + 100 * s.scale) / s.scale) << s.start
    over = protected(raw.to_bytes(8, "little"), codec.frame_id, 0)
    with pytest.raises(FrameError) as exc:
        codec.decode(bytes(over))
    assert exc.value.reason == Rejection.RANGE


def test_resolutions_fit_the_papers_magnitudes():
    p = PROTOCOL
    assert p["HipState"].signals[0].resolution <= 1e-5  # angles to about 10 urad
    assert p["HipState"].signals[0].maximum >= 3.14159
    assert p["TorqueCommand"].signals[0].maximum >= 10_000  # the default torque limits
    assert p["FootForce"].signals[0].maximum >= 1250 * 2    # b_i v at 1.25 m/s, with margin


def test_counter_check_accepts_sequence_and_rejects_replay():
    c = e2e.CounterCheck(max_delta=4)
    assert [c.accept(k % 15) for k in range(20)] == [Rejection.NONE] * 20
    assert c.accept(19 % 15) == Rejection.REPEATED        # last accepted: 4
    assert c.accept(10) == Rejection.SEQUENCE             # an old frame replayed (a jump of 6)
    assert c.accept(6) == Rejection.NONE and c.lost == 1  # 5 was lost: within the budget
    assert c.accept(14) == Rejection.SEQUENCE             # a jump of 8: rejected (and a candidate)
    assert c.accept(7) == Rejection.NONE and c.lost == 1  # the reference is still 6, not the rejected 14
    assert c.resyncs == 0


def test_after_a_gap_beyond_the_budget_the_second_valid_frame_is_taken():
    """AUTOSAR E2E's resynchronisation: a frame beyond the window is a candidate; the next one that
    follows it by one is taken and becomes the reference. A lone one changes nothing."""
    c = e2e.CounterCheck(max_delta=4)
    assert c.accept(0) == Rejection.NONE
    # 9 frames lost (1..9): 10 is beyond the window, 11 follows it: taken, the sender resynchronised.
    assert c.accept(10) == Rejection.SEQUENCE and c.accept(11) == Rejection.NONE and c.resyncs == 1
    assert c.accept(12) == Rejection.NONE and c.last == 12
    # A lone frame beyond the window (babble that passed the CRC, a replay) costs the sender nothing.
    assert c.accept(7) == Rejection.SEQUENCE and c.accept(13) == Rejection.NONE and c.resyncs == 1
    # ...nor a repeated candidate: two frames must follow one another.
    assert c.accept(3) == Rejection.SEQUENCE and c.accept(3) == Rejection.SEQUENCE and c.last == 13


def test_counter_15_is_rejected_and_never_becomes_the_reference():
    c = e2e.CounterCheck(max_delta=4)
    assert c.accept(14) == Rejection.NONE
    assert c.accept(15) == Rejection.COUNTER   # Profile 1 counts 0..14
    assert c.accept(0) == Rejection.NONE       # the next valid frame follows 14, not 15
    assert c.lost == 0


@given(counters=st.lists(st.integers(0, 15), max_size=60), max_delta=st.integers(1, 14))
def test_a_rejected_counter_never_moves_the_reference(counters, max_delta):
    """The reference is always the last accepted counter; a counter beyond the window is accepted only
    right after one it follows by one (the resynchronisation), never two rejections in a row."""
    c = e2e.CounterCheck(max_delta)
    reference, beyond = None, set()  # counters rejected as out of sequence since the last acceptance
    for k in counters:
        before = c.last
        reason = c.accept(k)
        if reason:
            assert c.last == before
            if reason == Rejection.SEQUENCE:
                beyond.add(k)
        else:
            if before is not None and not 0 < (k - before) % 15 <= max_delta:
                assert (k - 1) % 15 in beyond  # a resynchronisation: it follows a rejected one by one
            reference, beyond = k, set()
    assert c.last == reference


def test_lockstep_takes_one_frame_per_kind_and_tick_by_counter_and_epoch():
    """The tick key: tick k's counter (k mod 15) and its epoch (k div 15) in the CRC; one frame per tick."""
    codec = PROTOCOL["FootForce"]
    rejected = RejectionCounts()
    acceptance = Acceptance(codec, rejected, {}, max_delta=4)

    def frame(tick, value=10.0):
        return codec.encode((value, 1.0, 1.0), tick, e2e.tick_epoch(tick))

    assert acceptance.accept_tick(frame(31), 31) == codec.quantize((10.0, 1.0, 1.0))
    assert acceptance.accept_tick(frame(31), 31) is None                 # a duplicate: repeated
    assert acceptance.accept_tick(frame(31, 20.0), 31) is None           # the same key, other contents: conflicting
    assert acceptance.accept_tick(frame(16), 31) is None                 # tick 16: the same counter, another epoch
    assert acceptance.accept_tick(frame(32), 31) is None                 # a later tick's
    assert acceptance.accept_tick(frame(31), 32) is None                 # at tick 32, tick 31's again: repeated
    assert acceptance.accept_tick(codec.encode((10.0, 1.0, 1.0), 32), 32) is None  # no epoch: not a lockstep frame
    assert acceptance.accept_tick(frame(32), 32) is not None
    assert rejected.by_frame() == {"FootForce:conflicting": 1, "FootForce:crc": 2, "FootForce:repeated": 2,
                                   "FootForce:sequence": 1}
    # Across an epoch's edge the tick before is still told from corruption: repeated, not crc.
    assert acceptance.accept_tick(frame(44), 44) is not None and acceptance.accept_tick(frame(44), 45) is None
    assert rejected.by_frame()["FootForce:repeated"] == 3


def test_lockstep_copies_asked_for_are_neither_taken_nor_rejections_and_no_more_than_asked():
    """A receiver that asked for tick k's frame again (the original only slow) gets it twice: the
    copy, bit for bit the frame taken, is its answer (``copies``); one per ask, for that tick only;
    anything else with the key is refused as before."""
    codec = PROTOCOL["FootForce"]
    rejected = RejectionCounts()
    acceptance = Acceptance(codec, rejected, {}, max_delta=4)

    def frame(tick, value=10.0):
        return codec.encode((value, 1.0, 1.0), tick, e2e.tick_epoch(tick))

    acceptance.expect_copy(31)                                  # asked before the original came
    assert acceptance.accept_tick(frame(31), 31) is not None    # the original, late
    assert acceptance.accept_tick(frame(31), 31) is None        # the copy asked for
    assert acceptance.copies == 1 and rejected.total == 0
    assert acceptance.accept_tick(frame(31), 31) is None        # one copy per ask: a duplicate
    assert rejected.by_frame() == {"FootForce:repeated": 1}
    acceptance.expect_copy(31)
    assert acceptance.accept_tick(frame(31, 20.0), 31) is None  # the key, not the bytes taken: a second sender
    assert rejected.by_frame() == {"FootForce:conflicting": 1, "FootForce:repeated": 1} and acceptance.copies == 1
    acceptance.expect_copy(32)                                  # asked for the next tick before 31's copy came
    assert acceptance.accept_tick(frame(31), 32) is None        # tick 31's copy: still due
    assert acceptance.accept_tick(frame(32), 32) is not None
    assert acceptance.accept_tick(frame(31), 32) is None        # past tick 31: an old frame
    assert acceptance.copies == 2 and rejected.by_frame() == {"FootForce:conflicting": 1, "FootForce:repeated": 1,
                                                              "FootForce:sequence": 1}
    acceptance.expect_copy(44)                                  # across an epoch's edge, as the repeated rule
    assert acceptance.accept_tick(frame(44), 44) is not None and acceptance.accept_tick(frame(44), 45) is None
    assert acceptance.copies == 3 and rejected.total == 3


def test_rejections_are_counted_by_frame_and_reason():
    counts = RejectionCounts()
    for frame, reason in (("FootForce", Rejection.CRC), ("FootForce", Rejection.CRC),
                          ("HipState", Rejection.SEQUENCE), ("unknown", Rejection.UNKNOWN_ID)):
        counts.count(frame, reason)
    assert counts.total == 4
    assert counts.by_frame() == {"FootForce:crc": 2, "HipState:sequence": 1, "unknown:unknown_id": 1}
    assert counts.by_reason() == {"crc": 2, "sequence": 1, "unknown_id": 1}


def test_acceptance_decodes_checks_the_counter_and_counts_each_rejection():
    codec = PROTOCOL["FootForce"]
    rejected, lost = RejectionCounts(), {}
    acceptance = Acceptance(codec, rejected, lost, max_delta=4)
    assert acceptance.accept(codec.encode((10.0, 1.0, 1.0), 0)) == codec.quantize((10.0, 1.0, 1.0))
    bad = bytearray(codec.encode((20.0, 1.0, 1.0), 1))
    bad[3] ^= 0x10
    assert acceptance.accept(bytes(bad)) is None                                     # crc
    assert acceptance.accept(codec.encode((20.0, 1.0, 1.0), 0)) is None              # repeated
    assert acceptance.accept(codec.encode((20.0, 1.0, 1.0), 1), late=True) is None   # late
    assert acceptance.accept(codec.encode((30.0, 1.0, 1.0), 3)) == codec.quantize((30.0, 1.0, 1.0))
    assert rejected.by_frame() == {"FootForce:crc": 1, "FootForce:late": 1, "FootForce:repeated": 1}
    assert lost == {"FootForce": 2}  # counters 1 and 2 never accepted


def test_state_frames_are_the_dbcs_1_ms_plant_frames_in_order():
    plant_1ms = [m.name for m in DB.messages if m.senders == ["Plant"] and m.cycle_time == 1]
    assert list(STATE_FRAMES) == plant_1ms


def test_dbc_cycle_times_follow_the_control_period_and_status_cadence():
    imu = {"ImuAttitude", "ImuRate"}
    for m in DB.messages:
        if m.cycle_time and m.name not in imu:
            assert m.cycle_time in (PERIOD_S * 1e3, STATUS_EVERY_TICKS * PERIOD_S * 1e3), m.name
    assert PROTOCOL["TorqueCommand"].cycle_time_ms == PERIOD_S * 1e3
    assert PROTOCOL["ControllerStatus"].cycle_time_ms == STATUS_EVERY_TICKS * PERIOD_S * 1e3
    assert {PROTOCOL[n].cycle_time_ms for n in imu} == {10}  # the IMU at 100 Hz


def test_each_frame_names_its_buses_and_the_imu_travels_on_bus_0_only():
    assert DB.version == "lander_rt 5"
    assert PROTOCOL.buses == (0, 1, 2)  # leg i on bus i
    for name, m in PROTOCOL.messages.items():
        assert m.buses == ((0,) if name.startswith("Imu") else (0, 1, 2)), name
    assert {m.name for m in PROTOCOL.on_bus(1)} == set(PROTOCOL.messages) - {"ImuAttitude", "ImuRate"}


@given(st.tuples(*[st.floats(-1.0, 1.0) for _ in range(4)]).filter(lambda q: sum(v * v for v in q) > 1e-6))
def test_the_imu_attitude_travels_as_a_vector_part_with_w_non_negative(q):
    import math

    from lander_rt.protocol.imu import attitude_from_signals, attitude_signals

    codec = PROTOCOL["ImuAttitude"]
    _, values = codec.decode(codec.encode(attitude_signals(q), 0))
    got = attitude_from_signals(*values)
    norm = math.sqrt(sum(v * v for v in q))
    want = [v / norm * (-1.0 if q[0] < 0 else 1.0) for v in q]
    assert got[0] >= 0.0
    # quantization 1/32767 per component (so that +-1 fit); w from 1 - |v|^2 loses accuracy only as w -> 0
    assert max(abs(a - b) for a, b in zip(got[1:], want[1:])) <= 1.6e-5
    # |w'^2 - w^2| = ||v|^2 - |v'|^2| <= D, so |w' - w| <= min(sqrt(D), D / w)
    eps = 0.5 / 32767
    d = 2.0 * math.sqrt(3.0) * eps + 3.0 * eps * eps
    assert abs(got[0] - want[0]) <= min(math.sqrt(d), d / max(want[0], 1e-300)) * (1 + 1e-9)


def test_bus_load_of_the_dbc_fits_each_bus():
    assert frame_bits(8) == 135
    # Every frame the DBC puts on a leg's bus: four at 1 kHz, three heartbeats (ControllerStatus,
    # PlantStatus, NodeChallenge) at 10 Hz, NodeCommand and TickRequest (on demand) and NavEstimate at
    # 10 Hz; on bus 0 also the IMU's two frames at 100 Hz.
    for bus in (0, 1, 2):
        load = bus_load(PROTOCOL, bus=bus)
        imu = 2 if bus == 0 else 0
        assert {name for name, *_ in load.rows} == {m.name for m in PROTOCOL.on_bus(bus)}
        assert load.load == pytest.approx((4 * 1000 + imu * 100 + 6 * 10) * 135 / 1e6)
        assert load.load <= 0.70
    assert "bus 0: worst-case load 57.5 %" in bus_load(PROTOCOL, bus=0).table()
    assert check_bus_load(PROTOCOL).bus == 0  # the most loaded


def test_bus_load_refuses_a_configuration_that_does_not_fit():
    with pytest.raises(BusOverloaded, match="exceeds 70"):
        check_bus_load(PROTOCOL, control_rate_hz=2000.0)
    with pytest.raises(BusOverloaded):
        check_bus_load(PROTOCOL, bitrate=500_000)


@pytest.mark.parametrize("name", ["TorqueCommand", "FootForce"])
def test_caller_errors_raise_instead_of_sending_something(name):
    codec = PROTOCOL[name]
    n = len(codec.signals)
    with pytest.raises(ValueError, match="NaN"):
        codec.saturate((float("nan"),) + (0.0,) * (n - 1))
    clamped = codec.saturate((float("inf"), float("-inf")) + (0.0,) * (n - 2))
    assert clamped[:2] == (codec.signals[0].maximum, codec.signals[1].minimum)
    for values in ((1.0,) * (n - 1), (1.0,) * (n + 1)):
        with pytest.raises(ValueError, match=f"{n} signals"):
            codec.encode(values, 0)
        with pytest.raises(ValueError, match=f"{n} signals"):
            codec.saturate(values)


def test_rejections_of_one_reason_name_each_frame():
    counts = RejectionCounts()
    for frame, reason in (("HipState", Rejection.CONFLICTING), ("FootForce", Rejection.CONFLICTING),
                          ("HipState", Rejection.CRC), ("TorqueCommand", Rejection.FOREIGN)):
        counts.count(frame, reason)
    assert counts.of_reason(Rejection.CONFLICTING) == {"FootForce:conflicting": 1, "HipState:conflicting": 1}
    assert counts.of_reason(Rejection.FOREIGN) == {"TorqueCommand:foreign": 1} and counts.of_reason(Rejection.LATE) == {}


class ReferenceCounterCheck:
    """The alive counter's rule as docs/can.md and lrt_e2e.h state it, in Python: the reference the
    core's C (lrt_e2e_counter_accept, which the node runs) is checked against."""

    def __init__(self, max_delta):
        self.max_delta, self.last, self.candidate, self.lost, self.resyncs = max_delta, None, None, 0, 0

    def accept(self, counter):
        if not 0 <= counter < 15:
            return Rejection.COUNTER
        if self.last is None:
            self.last = counter
            return Rejection.NONE
        delta = (counter - self.last) % 15
        if delta == 0:
            return Rejection.REPEATED
        if delta <= self.max_delta:
            self.lost += delta - 1
            self.last, self.candidate = counter, None
            return Rejection.NONE
        if self.candidate is not None and (counter - self.candidate) % 15 == 1:
            self.last, self.candidate = counter, None
            self.resyncs += 1
            return Rejection.NONE
        self.candidate = counter
        return Rejection.SEQUENCE


def test_the_cores_counter_check_is_the_rule_on_ten_thousand_random_sequences():
    """10^4 random sequences of 60 counters (valid, 15, and ints far outside), every max_delta,
    resets between: every verdict, reference, lost and resync count the reference's."""
    rng = random.Random(20261220)
    for n in range(10_000):
        max_delta = rng.randint(1, 14)
        core, ref = e2e.CounterCheck(max_delta), ReferenceCounterCheck(max_delta)
        for _ in range(60):
            r = rng.random()
            counter = rng.randint(0, 14) if r < 0.9 else (15 if r < 0.95 else rng.choice([-1, 16, 2**40, -2**40]))
            if rng.random() < 0.01:
                core.reset()
                ref.last = ref.candidate = None
            assert core.accept(counter) == ref.accept(counter), (n, counter)
            assert (core.last, core.lost, core.resyncs) == (ref.last, ref.lost, ref.resyncs)


def test_the_cores_crc_takes_a_frame_being_built_and_protects_every_bit():
    start = e2e.epoch_start(e2e.data_id_start(0x123), 4242)
    frame = bytearray(b"\x00\x05\x11\x22\x33\x44\x55\x66")
    frame[0] = e2e.p01_crc(frame, start)
    assert e2e.p01_crc(bytes(frame), start) == frame[0] == e2e.p01_crc(memoryview(frame), start)
    for byte in range(1, 8):
        for bit in range(8):
            flipped = bytearray(frame)
            flipped[byte] ^= 1 << bit
            assert e2e.p01_crc(flipped, start) != frame[0]   # CRC-8 catches every single-bit error


def reference_encode(m, values, counter, crc_start):
    """The DBC's rule in Python (the codec before it moved into the core): each value's raw integer by
    round-half-even of (v - offset) / scale, masked into its bits; the counter in byte 1's low nibble."""
    raw = (counter % 15) << 8
    for s, v in zip(m.signals, values):
        if not s.minimum <= v <= s.maximum:
            return None
        raw |= (round((v - s.offset) / s.scale) & ((1 << s.length) - 1)) << s.start
    body = raw.to_bytes(m.length, "little")
    return bytes((e2e.p01_crc(body, crc_start),)) + body[1:]


def reference_decode(m, data, crc_start):
    if e2e.p01_crc(data, crc_start) != data[0]:
        return Rejection.CRC
    raw = int.from_bytes(data, "little")
    out = []
    for s in m.signals:
        v = (raw >> s.start) & ((1 << s.length) - 1)
        if s.signed and v & (1 << (s.length - 1)):
            v -= 1 << s.length
        phys = v * s.scale + s.offset
        if not s.minimum <= phys <= s.maximum:
            return Rejection.RANGE
        out.append(phys)
    return data[1] & 0x0F, tuple(out)


def test_the_cores_codec_is_the_dbcs_rule_on_every_message():
    """The core's codec (lrt_codec.c, which the node runs) against the rule in Python, every message of
    the DBC: 2000 value sets each (inside the range, at both ends, on rounding ties, just outside, NaN)
    and 2000 random frames each (a valid CRC most of the time): the same bytes, the same values to the
    bit, the same rejections."""
    rng = random.Random(20261220)
    for name, m in PROTOCOL.messages.items():
        for n in range(2000):
            values = []
            for s in m.signals:
                r = rng.random()
                if r < 0.6:
                    v = rng.uniform(s.minimum, s.maximum)
                elif r < 0.75:
                    v = rng.choice([s.minimum, s.maximum])
                elif r < 0.9:
                    k = rng.randint(int(s.minimum / s.scale), int(s.maximum / s.scale) - 1)
                    v = min(max((k + 0.5) * s.scale, s.minimum), s.maximum)   # a rounding tie, near enough
                elif r < 0.97:
                    v = rng.choice([s.minimum - s.scale, s.maximum + s.scale])
                else:
                    v = float("nan")
                values.append(v)
            counter, epoch = rng.randint(0, 100), rng.choice([None, rng.randint(0, 65535)])
            start = m._start(epoch)
            want = reference_encode(m, values, counter, start)
            if want is None:
                with pytest.raises(ValueError, match="outside its DBC range"):
                    m.encode(values, counter, epoch)
            else:
                assert m.encode(values, counter, epoch) == want, (name, values)
        for n in range(2000):
            data = bytearray(rng.getrandbits(8) for _ in range(m.length))
            epoch = rng.choice([None, rng.randint(0, 65535)])
            start = m._start(epoch)
            if rng.random() < 0.8:
                data[0] = e2e.p01_crc(bytes(data), start)
            want = reference_decode(m, bytes(data), start)
            if isinstance(want, Rejection):
                with pytest.raises(FrameError) as err:
                    m.decode(bytes(data), epoch)
                assert err.value.reason == want, name
            else:
                got = m.decode(bytes(data), epoch)
                assert got[0] == want[0] and [x.hex() for x in got[1]] == [x.hex() for x in want[1]], name


def test_the_cores_e2e_takes_what_the_python_rule_took():
    """Both bytes of a data ID (an ID beyond 16 bits masked, as before), a register kept to a byte,
    and a window that is not a whole number from 1 to 14 refused in one ValueError."""
    assert e2e.data_id_start(0x12345) == e2e.data_id_start(0x2345)
    assert e2e.crc8_sae_j1850(b"ab", 300, True) == e2e.crc8_sae_j1850(b"ab")
    for bad in (0, 15, -1, 4.0, 2**31):
        with pytest.raises(ValueError, match="max_delta"):
            e2e.CounterCheck(bad)
